#include "train/trainer.h"

#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <map>
#include <random>
#include <sstream>

#include <ATen/CPUGeneratorImpl.h>

#include "text/sentence_encoder.h"
#include "tokenizer/hdf5_io.h"
#include "tokenizer/model.h"
#include "train/adam.h"
#include "train/distributed.h"
#include "train/fine_tune.h"
#include "train/run_schedule.h"
#include "train/losses.h"
#include "train/rig_variants.h"
#include "train/sampler.h"
#include "train/weight_average.h"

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
  Status status;  // a failed variant
  double loss = 0, jp = 0, commitment = 0, windows = 0;
  std::map<std::string, double> parts;
  std::vector<tokenizer::CodebookStatistics> codebook;  // per sub-batch, in slot order
  std::vector<int64_t> slots;                           // the slot of each codebook entry
  // this process's sub-batches: what each was encoded and decoded on, and its loss per window
  std::vector<std::pair<std::string, double>> sub_batches;
};

// The rig variants of a run (train.rig_variants) and how sub-batches use them.
struct Variants {
  const Corpus* corpus = nullptr;
  std::vector<std::vector<VariantRig>> rigs;  // [corpus rig][k]
  FeatureOptions features;
  double fps = 20;
  double share = 0;  // training: fraction of sub-batches retargeted
  int shapes_per_rig = 0;        // rigs[r][0..shapes_per_rig) are shape variants, the rest
  double reference_share = 0;    // reference-pose ones; training: the own-reference share
  bool empty() const { return rigs.empty(); }
};
// kShare: training's seeded shares; kAll: every sub-batch decoded on a variant; kReference:
// every sub-batch encoded and decoded on one reference-pose variant (a user's file's case).
enum class Retarget { kNone, kShare, kAll, kReference };
// Normalised features beyond this many standard deviations (and twice the rig's own largest)
// mark a degenerate variant.
constexpr double kVariantFeatureBound = 40;
// A sub-batch loss this many times the running mean is logged as a spike.
constexpr double kSpikeFactor = 10;

// Forward (and backward when `train`) of the sub-batches; loss weighted by windows. With
// kShare a seeded share of the sub-batches is encoded on its rig and decoded on one of its
// variants (or the other way round); with kAll every one is decoded on a variant.
StepResult RunBatches(tokenizer::TokenizerModel& model, const std::vector<SubBatch>& batches,
                      const std::vector<tokenizer::RigTensors>& rigs, bool train, uint64_t seed,
                      int64_t step, int global_batch, const Variants* variants = nullptr,
                      Retarget retarget = Retarget::kNone) {
  const tokenizer::TokenizerConfig& cfg = model.config();
  StepResult r;
  std::mt19937_64 rng(StepSeed(seed, step, 3));
  int active = cfg.bottleneck.layers;
  if (train && std::uniform_real_distribution<double>(0, 1)(rng) < cfg.bottleneck.quantizer_dropout) {
    active = std::uniform_int_distribution<int>(1, cfg.bottleneck.layers)(rng);
  }
  double total_windows = 0;
  for (const SubBatch& sb : batches) total_windows += sb.features.size(0);
  for (const SubBatch& sb : batches) {
    const tokenizer::RigTensors* in_rig = &rigs[sb.rig];
    const tokenizer::RigTensors* out_rig = in_rig;
    torch::Tensor in_raw = sb.features, out_raw = sb.features;
    std::string route;  // for the log of loss spikes
    int k_used = 0;
    if (variants != nullptr && retarget != Retarget::kNone && !variants->empty() &&
        !variants->rigs[sb.rig].empty()) {
      const std::vector<VariantRig>& mine = variants->rigs[sb.rig];
      const int references = static_cast<int>(mine.size()) - variants->shapes_per_rig;
      // its own stream, so runs without the share keep their draws
      std::mt19937_64 own(StepSeed(seed, step, 6 + 1000 * sb.slot));
      const bool own_reference =
          references > 0 &&
          (retarget == Retarget::kReference ||
           (retarget == Retarget::kShare && variants->reference_share > 0 &&
            std::uniform_real_distribution<double>(0, 1)(own) < variants->reference_share));
      std::mt19937_64 vr(StepSeed(seed, step, 5 + 1000 * sb.slot));
      std::uniform_real_distribution<double> unit(0, 1);
      if (own_reference) {
        const int k = variants->shapes_per_rig +
                      (retarget == Retarget::kReference
                           ? (sb.rig + sb.slot) % references
                           : std::uniform_int_distribution<int>(0, references - 1)(own));
        auto f = VariantFeatures(variants->corpus->rigs[sb.rig], mine[k], sb.features,
                                 variants->fps, variants->features);
        if (!f.ok()) {
          r.status = f.status();
          return r;
        }
        in_raw = out_raw = std::move(f).value();
        in_rig = out_rig = &mine[k].tensors;
        k_used = k;
      }
      const bool use =
          !own_reference && retarget != Retarget::kReference &&
          (retarget == Retarget::kAll || unit(vr) < variants->share);
      const int k = retarget == Retarget::kAll
                        ? (sb.rig + sb.slot) % static_cast<int>(mine.size())
                        : std::uniform_int_distribution<int>(0, static_cast<int>(mine.size()) - 1)(vr);
      const bool onto_variant = retarget == Retarget::kAll || unit(vr) < 0.5;
      if (use) {
        k_used = k;
        auto f = VariantFeatures(variants->corpus->rigs[sb.rig], mine[k], sb.features,
                                 variants->fps, variants->features);
        if (!f.ok()) {
          r.status = f.status();
          return r;
        }
        (onto_variant ? out_raw : in_raw) = std::move(f).value();
        (onto_variant ? out_rig : in_rig) = &mine[k].tensors;
      }
      if (own_reference || use) {
        route = variants->corpus->rigs[sb.rig].name + (own_reference ? " on " : onto_variant ? " -> " : " <- ") +
                mine[k_used].rig.name;
      }
    }
    const int64_t B = sb.features.size(0);
    // per slot, so a data-parallel rank draws the noise one process would for this slot
    auto noise_gen = at::make_generator<at::CPUGeneratorImpl>(StepSeed(seed, step, 4 + 1000 * sb.slot));
    const double share = B / static_cast<double>(train ? global_batch : total_windows);
    const torch::Tensor input = model.NormalizeInput(in_raw, *in_rig);
    tokenizer::EncodeResult enc = model.network->Encode(input, *in_rig);
    torch::Tensor latent = enc.latent, reg;
    if (cfg.bottleneck.kind == "rvq") {
      const int64_t Tq = latent.size(1), L = latent.size(2);
      tokenizer::QuantizeResult q =
          model.network->quantizer()->forward(latent.reshape({B * Tq, L}), active, train);
      latent = q.quantized.view({B, Tq, L});
      reg = cfg.bottleneck.commitment * q.commitment;
      r.commitment += q.commitment.item<double>() * share;
      if (train) {
        r.codebook.push_back(std::move(q.statistics));
        r.slots.push_back(sb.slot);
      }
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
    const torch::Tensor output = model.network->Decode(latent, *out_rig);
    const torch::Tensor target = out_rig == in_rig ? input : model.NormalizeInput(out_raw, *out_rig);
    LossTerms terms = ReconstructionLoss(model, out_raw, target, output, *out_rig);
    const torch::Tensor loss = (terms.total + reg) * share;
    if (train) loss.backward();
    const double loss_value = loss.item<double>();
    r.loss += loss_value;
    if (train) {
      r.sub_batches.emplace_back(route.empty() ? (variants != nullptr && variants->corpus != nullptr
                                                      ? variants->corpus->rigs[sb.rig].name
                                                      : std::to_string(sb.rig))
                                               : route,
                                 loss_value / share);
    }
    r.jp += terms.joint_position_error * share;
    for (const auto& [k, v] : terms.values) r.parts[k] += v * share;
    r.windows += B;
  }
  return r;
}

std::string Fmt(double v, int p = 4) {
  std::ostringstream o;
  o << std::setprecision(p) << v;
  return o.str();
}

// Sums the step's codebook statistics and logged numbers over the ranks, and gathers the
// residual samples in slot order (what one process holding every slot would have merged).
Status SyncStep(Communicator& comm, StepResult* r, tokenizer::CodebookStatistics* merged) {
  if (!r->codebook.empty()) *merged = Merge(r->codebook);
  if (comm.world() == 1) return Status::Ok();
  std::vector<double> numbers = {r->loss, r->jp, r->commitment, r->windows};
  for (const auto& [k, v] : r->parts) numbers.push_back(v);
  torch::Tensor scalars = torch::tensor(numbers, torch::kDouble).to(torch::kFloat);
  std::vector<torch::Tensor> sums = {scalars};
  if (!merged->empty()) sums = {scalars, merged->counts, merged->sums};
  Status s = comm.AllReduceSum(sums);
  if (!s.ok()) return s;
  r->loss = scalars[0].item<double>();
  r->jp = scalars[1].item<double>();
  r->commitment = scalars[2].item<double>();
  r->windows = scalars[3].item<double>();
  int i = 4;
  for (auto& [k, v] : r->parts) v = scalars[i++].item<double>();
  if (merged->empty()) return Status::Ok();
  // samples [Q, S, D] of each sub-batch -> rows [S, Q, D], with each sub-batch's row count
  // and slot (BalanceSlots decides which rank holds which slot)
  std::vector<int64_t> local_counts;
  for (const auto& st : r->codebook) local_counts.push_back(st.samples.size(1));
  auto rows = comm.AllGatherRows(merged->samples.transpose(0, 1).contiguous());
  if (!rows.ok()) return rows.status();
  auto counts = comm.AllGatherRows(torch::tensor(local_counts, torch::kLong));
  if (!counts.ok()) return counts.status();
  auto slots = comm.AllGatherRows(torch::tensor(r->slots, torch::kLong));
  if (!slots.ok()) return slots.status();
  std::map<int64_t, torch::Tensor> by_slot;
  for (int rank = 0; rank < comm.world(); ++rank) {
    int64_t offset = 0;
    for (int64_t i = 0; i < (*counts)[rank].size(0); ++i) {
      const int64_t n = (*counts)[rank][i].item<int64_t>();
      by_slot[(*slots)[rank][i].item<int64_t>()] = (*rows)[rank].narrow(0, offset, n);
      offset += n;
    }
  }
  std::vector<torch::Tensor> ordered;
  for (auto& [slot, t] : by_slot) ordered.push_back(t);
  merged->samples = torch::cat(ordered).transpose(0, 1).contiguous();
  return Status::Ok();
}

// A digest of what every rank must agree on.
std::string RunKey(const tokenizer::TokenizerConfig& cfg, uint64_t seed, int64_t last) {
  const std::string s = tokenizer::TokenizerConfigToYaml(cfg) + " seed " + std::to_string(seed) +
                        " last " + std::to_string(last);
  return tokenizer::HexDigest(s.data(), s.size());
}

}  // namespace

Status TrainTokenizer(const TrainTokenizerOptions& o, std::ostream& log) {
  text::SetTorchThreads(o.threads);
  // The config: the file given, or (fine-tuning without one) the --init-from model's own.
  Result<tokenizer::TokenizerConfig> config = Status::Error("no config");
  std::unique_ptr<tokenizer::TokenizerModel> source;
  if (!o.init_from.empty()) {
    auto loaded = tokenizer::LoadTokenizerModel(o.init_from);
    if (!loaded.ok()) return loaded.status();
    source = std::move(loaded).value();
  }
  if (!o.config.empty()) {
    config = tokenizer::LoadTokenizerConfig(o.config);
  } else if (source) {
    config = source->config();
  }
  if (!config.ok()) return config.status();
  if (o.batch > 0) config->train.batch = o.batch;
  if (o.steps >= 0) config->train.steps = static_cast<int>(o.steps);
  if (o.lr > 0) config->train.lr = o.lr;
  if (o.warmup_steps >= 0) config->train.warmup_steps = o.warmup_steps;
  config->train.rigs_per_step = std::min(config->train.rigs_per_step, config->train.batch);
  Status valid = config->Validate();
  if (!valid.ok()) return valid.WithPrefix("options");
  if (config->train.rigs_per_step < o.distributed.world_size) {
    return Status::Error("a world of " + std::to_string(o.distributed.world_size) +
                         " ranks needs at least as many rigs per step (train.rigs_per_step " +
                         std::to_string(config->train.rigs_per_step) + "): each rank takes "
                         "whole per-rig sub-batches");
  }
  const bool root = o.distributed.rank == 0;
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
  std::string validation_split = o.validation_split;
  if (!corpus_options.manifest.empty()) {
    corpus_options.splits = {"train"};
    if (!validation_split.empty()) corpus_options.splits.push_back(validation_split);
  }
  auto corpus = LoadCorpus(corpus_options, config->data, encoder->get());
  if (!corpus.ok()) return corpus.status();
  if (o.holdout_every > 0 && HoldOutClips(&*corpus, o.holdout_every) > 0) {
    validation_split = "heldout";
  }
  std::vector<int> train_clips, val_clips;
  for (size_t i = 0; i < corpus->clips.size(); ++i) {
    if (corpus->clips[i].split == "train") train_clips.push_back(static_cast<int>(i));
    if (corpus->clips[i].split == validation_split) val_clips.push_back(static_cast<int>(i));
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
  } else if (source) {
    tokenizer::TokenizerConfig merged = source->config();
    merged.train = config->train;
    merged.loss = config->loss;
    // The intake is the corpus's: a run may move a model to the standing reference poses.
    merged.data.reference = config->data.reference;
    if (tokenizer::TokenizerConfigToYaml(merged) != tokenizer::TokenizerConfigToYaml(*config)) {
      log << "init-from: model, bottleneck and data sections come from " << o.init_from << "\n";
    }
    model = std::make_unique<tokenizer::TokenizerModel>(merged, source->stats(), o.seed);
    torch::NoGradGuard no_grad;
    auto src = source->network->named_parameters(true);
    for (auto& p : model->network->named_parameters(true)) {
      if (!o.reinitialize) p.value().copy_(src[p.key()]);
    }
    auto srcb = source->network->named_buffers(true);
    for (auto& b : model->network->named_buffers(true)) {
      if (!o.reinitialize) b.value().copy_(srcb[b.key()]);
    }
  } else {
    auto stats = ComputeCorpusStats(*corpus, train_clips);
    if (!stats.ok()) return stats.status();
    model = std::make_unique<tokenizer::TokenizerModel>(*config, *stats, o.seed);
  }
  source.reset();
  const tokenizer::TokenizerConfig& cfg = model->config();
  if (!o.init_from.empty() && root) {
    for (const std::string& w : StatisticsWarnings(*corpus, train_clips, model->stats())) {
      log << "warning: " << w << "\n";
      if (!o.quiet) std::cerr << "warning: " << w << "\n";
    }
  }
  std::vector<tokenizer::RigTensors> rigs;
  for (const CorpusRig& rig : corpus->rigs) {
    auto t = pipeline::MakeRigTensors(rig, model->stats(), cfg.model.text_dim);
    if (!t.ok()) return t.status();
    rigs.push_back(std::move(t).value());
  }
  Variants variants;
  variants.corpus = &*corpus;
  variants.fps = cfg.data.fps;
  variants.share = cfg.train.retarget_share;
  variants.shapes_per_rig = cfg.train.rig_variants;
  variants.reference_share = cfg.train.reference_share;
  variants.features.contact_height = cfg.data.contact_height;
  variants.features.contact_speed = cfg.data.contact_speed;
  if (cfg.train.rig_variants > 0 || cfg.train.reference_variants > 0) {
    const auto began = Clock::now();
    auto made = MakeVariantRigs(*corpus, cfg.train.rig_variants, o.seed, model->stats(),
                                cfg.model.text_dim, encoder->get(), cfg.train.reference_variants,
                                train_clips, cfg.data.reference == "standing");
    if (!made.ok()) return made.status().WithPrefix("train.rig_variants");
    variants.rigs = std::move(made).value();
    // A variant whose features of its rig's first training window lie far outside the
    // statistics (a degenerate canonical form: a flat rig measured sideways, say) would blow
    // the loss and the codebooks up; such variants are left out and named.
    int dropped = 0;
    for (size_t r = 0; r < variants.rigs.size(); ++r) {
      const auto first = std::find_if(train_clips.begin(), train_clips.end(),
                                      [&](int c) { return corpus->clips[c].rig == static_cast<int>(r); });
      if (first == train_clips.end()) continue;
      const CorpusClip& clip = corpus->clips[*first];
      const torch::Tensor window =
          clip.features.narrow(0, 0, std::min<int64_t>(clip.frames(), cfg.data.window)).unsqueeze(0);
      const double base = model->NormalizeInput(window, rigs[r]).abs().max().item<double>();
      std::vector<VariantRig> kept;
      int kept_shapes = 0;
      for (size_t k = 0; k < variants.rigs[r].size(); ++k) {
        VariantRig& v = variants.rigs[r][k];
        auto f = VariantFeatures(corpus->rigs[r], v, window, cfg.data.fps, variants.features);
        const double worst =
            f.ok() ? model->NormalizeInput(*f, v.tensors).abs().max().item<double>() : INFINITY;
        if (std::isfinite(worst) && worst <= std::max(kVariantFeatureBound, 2 * base)) {
          kept_shapes += static_cast<int>(k) < cfg.train.rig_variants;
          kept.push_back(std::move(v));
          continue;
        }
        ++dropped;
        log << "rig variant left out: " << v.rig.name << " (its largest normalised feature "
            << Fmt(worst, 3) << " sd, the rig's own " << Fmt(base, 3) << ")\n";
      }
      if (kept_shapes != cfg.train.rig_variants) {
        return Status::Error("train.rig_variants: a shape variant of " + corpus->rigs[r].name +
                             " is degenerate");
      }
      variants.rigs[r] = std::move(kept);
    }
    if (dropped > 0) log << "rig variants left out: " << dropped << "\n";
    log << "rig variants: " << cfg.train.rig_variants << " shape and "
        << cfg.train.reference_variants << " reference-pose variants of each of "
        << corpus->rigs.size() << " rigs in "
        << Fmt(std::chrono::duration<double>(Clock::now() - began).count(), 3)
        << " s, retarget share " << variants.share << ", own-reference share "
        << variants.reference_share << "\n";
  }
  WindowSampler sampler(*corpus, train_clips, cfg.data, cfg.bottleneck.downsample);
  WindowSampler validation(*corpus, val_clips, cfg.data, cfg.bottleneck.downsample);
  const std::vector<SubBatch> val_batches =
      val_clips.empty() ? std::vector<SubBatch>{} : validation.Fixed(o.validation_clips);

  auto trainable = TrainableParameters(model->network->named_parameters(), o.freeze, false);
  if (!trainable.ok()) return trainable.status();
  const bool codebooks_frozen =
      std::find(o.freeze.begin(), o.freeze.end(), "codebooks") != o.freeze.end();
  Adam adam(*trainable, cfg.train.adam_beta1, cfg.train.adam_beta2);
  if (resumed) {
    Status s = adam.Load(state);
    if (!s.ok()) return s.WithPrefix(checkpoint_path);
  }
  int64_t step = resumed ? state.step : 0;
  // --steps wins on --resume too (the checkpoint's config holds the first run's budget)
  const int64_t last = o.steps >= 0 ? o.steps : cfg.train.steps;

  // Data parallelism: join, then start from rank 0's state (its checkpoint, or its model).
  std::string key_text = RunKey(cfg, o.seed, last);
  for (const std::string& f : o.freeze) key_text += " freeze " + f;
  auto comm = Communicator::Connect(o.distributed, key_text);
  if (!comm.ok()) return comm.status();
  Status started = (*comm)->BroadcastStart(*model->network, adam, &step);
  if (!started.ok()) return started;
  const int rank = (*comm)->rank(), world = (*comm)->world();
  // Every rank has the same weights after each step, so rank 0 alone keeps their average.
  WeightAverage average(model->network->named_parameters(), root ? cfg.train.weight_average : 0);
  if (resumed) {
    Status s = average.Load(state);
    if (!s.ok()) return s.WithPrefix(checkpoint_path);
  }
  for (const std::string& why : corpus->skipped) log << "skipped " << why << "\n";
  log << "train tokenizer: config " << cfg.name << ", " << model->ParameterCount()
      << " parameters, " << train_clips.size() << " training clips on "
      << corpus->rigs.size() << " rigs, " << val_clips.size() << " validation clips, batch "
      << cfg.train.batch << " over " << cfg.train.rigs_per_step << " rigs, steps " << step
      << " -> " << last << ", seed " << o.seed << ", threads " << o.threads
      << (resumed ? ", resumed" : "");
  if (!o.freeze.empty()) {
    log << ", frozen:";
    for (const std::string& f : o.freeze) log << " " << f;
  }
  if (world > 1) log << ", rank " << rank << " of " << world;
  log << "\n";

  auto save = [&](bool final_model) -> Status {
    if (!root) return Status::Ok();
    tokenizer::TrainingState s;
    s.step = step;
    adam.Save(&s);
    average.Save(&s);
    Status ok = tokenizer::SaveTokenizerModel(checkpoint_path, *model, &s);
    if (ok.ok() && final_model) {
      WeightAverage::Swapped averaged = average.SwapIn();
      std::map<std::string, std::string> attributes = {{"trained_steps", std::to_string(step)}};
      if (average.enabled()) attributes["weight_average"] = Fmt(cfg.train.weight_average, 6);
      ok = tokenizer::SaveTokenizerModel(model_path, *model, nullptr, o.half_model, attributes);
    }
    return ok;
  };

  RunSchedule schedule(cfg.train.checkpoint_minutes, o.max_minutes);
  auto window_clock = Clock::now();
  double windows_since = 0, loss_acc = 0, jp_acc = 0, comm_since = 0;
  int acc_n = 0;
  model->network->train();
  double typical_loss = 0;  // a running mean of sub-batch losses (spikes clipped)
  while (step < last) {
    const double lr = LearningRate(cfg.train, step);
    const std::vector<SubBatch> batches = sampler.Sample(
        o.seed, step, cfg.train.batch, cfg.train.rigs_per_step, rank, world);
    adam.ZeroGrad();
    StepResult r = RunBatches(*model, batches, rigs, true, o.seed, step, cfg.train.batch,
                              &variants, Retarget::kShare);
    if (!r.status.ok()) return r.status.WithPrefix("step " + std::to_string(step));
    // A sub-batch far above the run's usual loss is named in this rank's log: which rigs or
    // variants make training unstable.
    for (const auto& [route, sub_loss] : r.sub_batches) {
      if (typical_loss > 0 && sub_loss > kSpikeFactor * typical_loss) {
        log << "loss spike at step " << step + 1 << ": " << Fmt(sub_loss) << " (usually "
            << Fmt(typical_loss, 3) << ") on " << route << "\n";
      }
      typical_loss = typical_loss > 0 ? 0.99 * typical_loss + 0.01 * std::min(sub_loss, 3 * typical_loss)
                                      : sub_loss;
    }
    const double comm_before = (*comm)->communication_seconds();
    Status synced = (*comm)->AllReduceGradients(adam.params());
    tokenizer::CodebookStatistics codebook;
    if (synced.ok()) synced = SyncStep(**comm, &r, &codebook);
    if (!synced.ok()) return synced.WithPrefix("step " + std::to_string(step));
    comm_since += (*comm)->communication_seconds() - comm_before;
    if (!std::isfinite(r.loss)) {
      return Status::Error("step " + std::to_string(step) + ": loss is not finite; stopping (the "
                           "last checkpoint is kept)");
    }
    torch::nn::utils::clip_grad_norm_(adam.params(), cfg.train.grad_clip);
    adam.Step(lr, step);
    average.Update();
    if (cfg.bottleneck.kind == "rvq" && !codebooks_frozen) {
      model->network->quantizer()->ApplyUpdate(
          codebook, at::make_generator<at::CPUGeneratorImpl>(StepSeed(o.seed, step, 2)));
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
      if (world > 1) line << " | all-reduce " << Fmt(1000 * comm_since / acc_n, 3) << " ms/step";
      if (cfg.bottleneck.kind == "rvq" && step % (cfg.train.log_every * 5) == 0) {
        line << " | perplexity";
        for (double p : model->network->quantizer()->Perplexity()) line << " " << static_cast<int>(p);
      }
      log << line.str() << "\n" << std::flush;
      if (!o.quiet) std::cerr << line.str() << "\n";
      window_clock = now;
      windows_since = loss_acc = jp_acc = comm_since = 0;
      acc_n = 0;
    }
    if (root && !val_batches.empty() && (step % cfg.train.validate_every == 0 || step == last)) {
      torch::NoGradGuard no_grad;
      model->network->eval();
      WeightAverage::Swapped averaged = average.SwapIn();  // validate what the run ships
      StepResult v = RunBatches(*model, val_batches, rigs, false, o.seed, step, cfg.train.batch);
      log << "validate step " << step << " loss " << Fmt(v.loss) << " jp " << Fmt(100 * v.jp, 3)
          << "%h (" << v.windows << " " << validation_split << " windows, facing frame"
          << (average.enabled() ? ", weight average" : "") << ")\n";
      if (!variants.empty()) {
        StepResult vr = RunBatches(*model, val_batches, rigs, false, o.seed, step,
                                   cfg.train.batch, &variants, Retarget::kAll);
        if (!vr.status.ok()) return vr.status.WithPrefix("validation");
        log << "validate step " << step << " retarget jp " << Fmt(100 * vr.jp, 3)
            << "%h (the same windows decoded onto rig variants)\n";
        if (cfg.train.reference_variants > 0) {
          StepResult own = RunBatches(*model, val_batches, rigs, false, o.seed, step,
                                      cfg.train.batch, &variants, Retarget::kReference);
          if (!own.status.ok()) return own.status.WithPrefix("validation");
          log << "validate step " << step << " own-reference jp " << Fmt(100 * own.jp, 3)
              << "%h (the same windows encoded and decoded on reference-pose variants)\n";
        }
      }
      model->network->train();
      log << std::flush;
    }
    // Rank 0's clock decides for every rank.
    auto agreed = (*comm)->AgreeOn(static_cast<int>(schedule.AfterStep(step >= last)));
    if (!agreed.ok()) return agreed.status().WithPrefix("step " + std::to_string(step));
    const auto decided = static_cast<RunSchedule::Action>(*agreed);
    if (decided == RunSchedule::Action::kCheckpoint) {
      Status s = save(false);
      if (!s.ok()) return s;
      if (root) log << "checkpoint step " << step << " -> " << checkpoint_path << "\n" << std::flush;
    } else if (decided == RunSchedule::Action::kStop) {
      log << "time budget of " << o.max_minutes << " min used at step " << step << "\n";
      break;
    }
  }
  Status s = save(true);
  if (!s.ok()) return s;
  log << "done: step " << step << ", model " << (root ? model_path : "(rank 0 writes it)") << "\n";
  if (root && !o.init_from.empty() && !val_clips.empty()) {
    // Fine-tuning: the model before and after on the held-out clips, from their BVH files.
    std::vector<std::string> paths;
    for (int c : val_clips) paths.push_back(corpus->clips[c].path);
    auto before = ScoreTokenizer(o.init_from, paths, encoder->get(), o.corpus.profiles_dir);
    auto after = ScoreTokenizer(model_path, paths, encoder->get(), o.corpus.profiles_dir);
    if (!before.ok()) return before.status();
    if (!after.ok()) return after.status();
    std::ostringstream summary;
    summary << "held-out " << validation_split << " clips: " << after->clips << "\n"
            << "before: JR " << Fmt(before->jr, 3) << " rad, JP " << Fmt(before->jp, 3)
            << " %h, JPL " << Fmt(before->jp_local, 3) << " %h (" << o.init_from << ")\n"
            << "after:  JR " << Fmt(after->jr, 3) << " rad, JP " << Fmt(after->jp, 3)
            << " %h, JPL " << Fmt(after->jp_local, 3) << " %h (" << model_path << ")\n";
    log << summary.str() << std::flush;
    if (!o.quiet) std::cerr << summary.str();
  }
  return Status::Ok();
}

}  // namespace anyrig::train
