#include "train/trainer.h"

#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <random>
#include <sstream>

#include <ATen/CPUGeneratorImpl.h>

#include "text/sentence_encoder.h"
#include "tokenizer/model.h"
#include "train/adam.h"
#include "train/run_schedule.h"
#include "train/losses.h"
#include "train/sampler.h"

namespace anyrig::train {
namespace {

using Clock = std::chrono::steady_clock;

double LearningRate(const tokenizer::TrainConfig& t, int64_t step) {
  return WarmupDecayRate(t.lr, t.warmup_steps, t.decay_per_1000, t.min_lr_ratio, step);
}

tokenizer::CodebookStatistics Merge(const std::vector<tokenizer::CodebookStatistics>& all) {
  tokenizer::CodebookStatistics out;
  std::vector<torch::Tensor> samples;
  for (const auto& s : all) {
    if (s.empty()) continue;
    out.counts = out.counts.defined() ? out.counts + s.counts : s.counts.clone();
    out.sums = out.sums.defined() ? out.sums + s.sums : s.sums.clone();
    samples.push_back(s.samples);
  }
  if (!samples.empty()) out.samples = torch::cat(samples, 1);
  return out;
}

struct StepResult {
  double loss = 0, jp = 0, commitment = 0, windows = 0;
  std::map<std::string, double> parts;
  tokenizer::CodebookStatistics codebook;
};

// Forward (and backward when `train`) of the sub-batches; loss weighted by windows.
StepResult RunBatches(tokenizer::TokenizerModel& model, const std::vector<SubBatch>& batches,
                      const std::vector<tokenizer::RigTensors>& rigs, bool train, uint64_t seed,
                      int64_t step, int global_batch) {
  const tokenizer::TokenizerConfig& cfg = model.config();
  StepResult r;
  std::vector<tokenizer::CodebookStatistics> stats;
  std::mt19937_64 rng(StepSeed(seed, step, 3));
  int active = cfg.bottleneck.layers;
  if (train && std::uniform_real_distribution<double>(0, 1)(rng) < cfg.bottleneck.quantizer_dropout) {
    active = std::uniform_int_distribution<int>(1, cfg.bottleneck.layers)(rng);
  }
  auto noise_gen = at::make_generator<at::CPUGeneratorImpl>(StepSeed(seed, step, 4));
  double total_windows = 0;
  for (const SubBatch& sb : batches) total_windows += sb.features.size(0);
  for (const SubBatch& sb : batches) {
    const tokenizer::RigTensors& rig = rigs[sb.rig];
    const int64_t B = sb.features.size(0);
    const double share = B / static_cast<double>(train ? global_batch : total_windows);
    const torch::Tensor input = model.NormalizeInput(sb.features, rig);
    tokenizer::EncodeResult enc = model.network->Encode(input, rig);
    torch::Tensor latent = enc.latent, reg;
    if (cfg.bottleneck.kind == "rvq") {
      const int64_t Tq = latent.size(1), L = latent.size(2);
      tokenizer::QuantizeResult q =
          model.network->quantizer()->forward(latent.reshape({B * Tq, L}), active, train);
      latent = q.quantized.view({B, Tq, L});
      reg = cfg.bottleneck.commitment * q.commitment;
      r.commitment += q.commitment.item<double>() * share;
      if (train) stats.push_back(std::move(q.statistics));
    } else {
      if (train) {
        latent = enc.latent + torch::exp(0.5 * enc.logvar) *
                                  torch::randn(enc.latent.sizes(), noise_gen, torch::kFloat);
      }
      const torch::Tensor kl =
          -0.5 * (1 + enc.logvar - enc.latent.pow(2) - enc.logvar.exp()).mean();
      reg = cfg.bottleneck.kl_weight * kl;
      r.commitment += kl.item<double>() * share;
    }
    const torch::Tensor output = model.network->Decode(latent, rig);
    LossTerms terms = ReconstructionLoss(model, sb.features, input, output, rig);
    const torch::Tensor loss = (terms.total + reg) * share;
    if (train) loss.backward();
    r.loss += loss.item<double>();
    r.jp += terms.joint_position_error * share;
    for (const auto& [k, v] : terms.values) r.parts[k] += v * share;
    r.windows += B;
  }
  if (train) r.codebook = Merge(stats);
  return r;
}

std::string Fmt(double v, int p = 4) {
  std::ostringstream o;
  o << std::setprecision(p) << v;
  return o.str();
}

}  // namespace

Status TrainTokenizer(const TrainTokenizerOptions& o, std::ostream& log) {
  text::SetTorchThreads(o.threads);
  auto config = tokenizer::LoadTokenizerConfig(o.config);
  if (!config.ok()) return config.status();
  if (o.batch > 0) config->train.batch = o.batch;
  if (o.steps >= 0) config->train.steps = static_cast<int>(o.steps);
  config->train.rigs_per_step = std::min(config->train.rigs_per_step, config->train.batch);
  Status valid = config->Validate();
  if (!valid.ok()) return valid.WithPrefix("options");
  mkdir(o.out_dir.c_str(), 0755);
  struct stat st;
  if (stat(o.out_dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    return Status::Error(o.out_dir + ": cannot create the output folder");
  }
  const std::string checkpoint_path = o.out_dir + "/checkpoint.h5";
  const std::string model_path = o.out_dir + "/model.h5";

  auto encoder = text::SentenceEncoder::Load(text::DefaultWeightsPath());
  if (!encoder.ok()) return encoder.status().WithPrefix("sentence encoder");
  CorpusOptions corpus_options = o.corpus;
  if (corpus_options.cache.empty()) corpus_options.cache = o.out_dir + "/corpus.h5";
  corpus_options.verbose = !o.quiet;
  if (!corpus_options.manifest.empty()) {
    corpus_options.splits = {"train"};
    if (!o.validation_split.empty()) corpus_options.splits.push_back(o.validation_split);
  }
  auto corpus = LoadCorpus(corpus_options, config->data, encoder->get());
  if (!corpus.ok()) return corpus.status();
  std::vector<int> train_clips, val_clips;
  for (size_t i = 0; i < corpus->clips.size(); ++i) {
    if (corpus->clips[i].split == "train") train_clips.push_back(static_cast<int>(i));
    if (corpus->clips[i].split == o.validation_split) val_clips.push_back(static_cast<int>(i));
  }
  if (train_clips.empty()) return Status::Error("no training clip");

  // Model: resumed checkpoint, or weights and statistics of --init-from, or a new one.
  std::unique_ptr<tokenizer::TokenizerModel> model;
  tokenizer::TrainingState state;
  bool resumed = false;
  if (o.resume && stat(checkpoint_path.c_str(), &st) == 0) {
    auto loaded = tokenizer::LoadTokenizerModel(checkpoint_path, &state);
    if (!loaded.ok()) return loaded.status();
    model = std::move(loaded).value();
    resumed = true;
  } else if (!o.init_from.empty()) {
    auto loaded = tokenizer::LoadTokenizerModel(o.init_from);
    if (!loaded.ok()) return loaded.status();
    tokenizer::TokenizerConfig merged = (*loaded)->config();
    merged.train = config->train;
    merged.loss = config->loss;
    if (tokenizer::TokenizerConfigToYaml(merged) != tokenizer::TokenizerConfigToYaml(*config)) {
      log << "init-from: model, bottleneck and data sections come from " << o.init_from << "\n";
    }
    model = std::make_unique<tokenizer::TokenizerModel>(merged, (*loaded)->stats(), o.seed);
    torch::NoGradGuard no_grad;
    auto src = (*loaded)->network->named_parameters(true);
    for (auto& p : model->network->named_parameters(true)) p.value().copy_(src[p.key()]);
    auto srcb = (*loaded)->network->named_buffers(true);
    for (auto& b : model->network->named_buffers(true)) b.value().copy_(srcb[b.key()]);
  } else {
    auto stats = ComputeCorpusStats(*corpus, train_clips);
    if (!stats.ok()) return stats.status();
    model = std::make_unique<tokenizer::TokenizerModel>(*config, *stats, o.seed);
  }
  const tokenizer::TokenizerConfig& cfg = model->config();
  std::vector<tokenizer::RigTensors> rigs;
  for (const CorpusRig& rig : corpus->rigs) {
    auto t = MakeRigTensors(rig, model->stats(), cfg.model.text_dim);
    if (!t.ok()) return t.status();
    rigs.push_back(std::move(t).value());
  }
  WindowSampler sampler(*corpus, train_clips, cfg.data, cfg.bottleneck.downsample);
  WindowSampler validation(*corpus, val_clips, cfg.data, cfg.bottleneck.downsample);
  const std::vector<SubBatch> val_batches =
      val_clips.empty() ? std::vector<SubBatch>{} : validation.Fixed(o.validation_clips);

  Adam adam(model->network->named_parameters(), cfg.train.adam_beta1, cfg.train.adam_beta2);
  if (resumed) {
    Status s = adam.Load(state);
    if (!s.ok()) return s.WithPrefix(checkpoint_path);
  }
  int64_t step = resumed ? state.step : 0;
  // --steps wins on --resume too (the checkpoint's config holds the first run's budget)
  const int64_t last = o.steps >= 0 ? o.steps : cfg.train.steps;
  log << "train tokenizer: config " << cfg.name << ", " << model->ParameterCount()
      << " parameters, " << train_clips.size() << " training clips on "
      << corpus->rigs.size() << " rigs, " << val_clips.size() << " validation clips, batch "
      << cfg.train.batch << " over " << cfg.train.rigs_per_step << " rigs, steps " << step
      << " -> " << last << ", seed " << o.seed << ", threads " << o.threads
      << (resumed ? ", resumed" : "") << "\n";

  auto save = [&](bool final_model) -> Status {
    tokenizer::TrainingState s;
    s.step = step;
    adam.Save(&s);
    Status ok = tokenizer::SaveTokenizerModel(checkpoint_path, *model, &s);
    if (ok.ok() && final_model) {
      ok = tokenizer::SaveTokenizerModel(model_path, *model, nullptr, o.half_model,
                                         {{"trained_steps", std::to_string(step)}});
    }
    return ok;
  };

  RunSchedule schedule(cfg.train.checkpoint_minutes, o.max_minutes);
  auto window_clock = Clock::now();
  double windows_since = 0, loss_acc = 0, jp_acc = 0;
  int acc_n = 0;
  model->network->train();
  while (step < last) {
    const double lr = LearningRate(cfg.train, step);
    const std::vector<SubBatch> batches =
        sampler.Sample(o.seed, step, cfg.train.batch, cfg.train.rigs_per_step);
    for (auto& p : adam.params()) {
      if (p.grad().defined()) p.mutable_grad().zero_();
    }
    StepResult r = RunBatches(*model, batches, rigs, true, o.seed, step, cfg.train.batch);
    if (!std::isfinite(r.loss)) {
      return Status::Error("step " + std::to_string(step) + ": loss is not finite; stopping (the "
                           "last checkpoint is kept)");
    }
    torch::nn::utils::clip_grad_norm_(adam.params(), cfg.train.grad_clip);
    adam.Step(lr, step);
    if (cfg.bottleneck.kind == "rvq") {
      model->network->quantizer()->ApplyUpdate(
          r.codebook, at::make_generator<at::CPUGeneratorImpl>(StepSeed(o.seed, step, 2)));
    }
    ++step;
    windows_since += r.windows;
    loss_acc += r.loss;
    jp_acc += r.jp;
    ++acc_n;
    const auto now = Clock::now();
    if (step % cfg.train.log_every == 0 || step == last) {
      const double secs = std::chrono::duration<double>(now - window_clock).count();
      const double wps = windows_since / std::max(secs, 1e-9);
      const double eta = (last - step) * cfg.train.batch / std::max(wps, 1e-9);
      std::ostringstream line;
      line << "step " << step << "/" << last << " loss " << Fmt(loss_acc / acc_n) << " jp "
           << Fmt(100 * jp_acc / acc_n, 3) << "%h";
      for (const auto& [k, v] : r.parts) line << " " << k << " " << Fmt(v, 3);
      line << " commit " << Fmt(r.commitment, 3) << " lr " << Fmt(lr, 3) << " | "
           << Fmt(wps, 3) << " windows/s, ETA " << static_cast<int>(eta / 60) << " min";
      if (cfg.bottleneck.kind == "rvq" && step % (cfg.train.log_every * 5) == 0) {
        line << " | perplexity";
        for (double p : model->network->quantizer()->Perplexity()) line << " " << static_cast<int>(p);
      }
      log << line.str() << "\n" << std::flush;
      if (!o.quiet) std::cerr << line.str() << "\n";
      window_clock = now;
      windows_since = loss_acc = jp_acc = 0;
      acc_n = 0;
    }
    if (!val_batches.empty() && (step % cfg.train.validate_every == 0 || step == last)) {
      torch::NoGradGuard no_grad;
      model->network->eval();
      StepResult v = RunBatches(*model, val_batches, rigs, false, o.seed, step, cfg.train.batch);
      model->network->train();
      log << "validate step " << step << " loss " << Fmt(v.loss) << " jp " << Fmt(100 * v.jp, 3)
          << "%h (" << v.windows << " " << o.validation_split << " windows, facing frame)\n"
          << std::flush;
    }
    const RunSchedule::Action action = schedule.AfterStep(step >= last);
    if (action == RunSchedule::Action::kCheckpoint) {
      Status s = save(false);
      if (!s.ok()) return s;
      log << "checkpoint step " << step << " -> " << checkpoint_path << "\n" << std::flush;
    } else if (action == RunSchedule::Action::kStop) {
      log << "time budget of " << o.max_minutes << " min used at step " << step << "\n";
      break;
    }
  }
  Status s = save(true);
  if (!s.ok()) return s;
  log << "done: step " << step << ", model " << model_path << "\n";
  return Status::Ok();
}

}  // namespace anyrig::train
