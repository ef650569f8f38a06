// `anyrig bench tokenizer`: throughput of one training step and of tokenization of the SATA
// tokenizer on a synthetic batch shaped like the Python peer's (../shared/bench/peer_sata.py),
// printed as one JSON line; --profile FILE adds a table of LibTorch ops by self CPU time.
//
// The training step does the work of one real step of train/trainer.cc (RunBatches with one
// sub-batch, then clip, Adam and the codebook update); the peer's step is lighter (an MSE on
// the output, no FK losses, no commitment, no clipping, no codebook EMA).
#include <ATen/CPUGeneratorImpl.h>
#include <ATen/Parallel.h>
#include <ATen/record_function.h>
#include <sys/resource.h>
#include <torch/csrc/autograd/profiler_kineto.h>
#include <torch/torch.h>
#include <torch/version.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "app/cli_args.h"
#include "skeleton/file_io.h"
#include "app/command.h"
#include "skeleton/feature_stats.h"
#include "skeleton/features.h"
#include "text/sentence_encoder.h"
#include "tokenizer/attention_kernel.h"
#include "tokenizer/config.h"
#include "tokenizer/model.h"
#include "tokenizer/network.h"
#include "tokenizer/quantizer.h"
#include "tokenizer/rig_tensors.h"
#include "train/adam.h"
#include "train/losses.h"

namespace {

using anyrig::app::OptionSpec;
using anyrig::app::ParsedArgs;
namespace tok = anyrig::tokenizer;
using Clock = std::chrono::steady_clock;

constexpr int kExitInput = 1, kExitUsage = 2;

// Everything `anyrig bench tokenizer` takes; each field's default is what --help prints.
struct BenchOptions {
  std::string config;   // configs/tokenizer/<name>.yaml (required)
  int batch = 8;        // windows per step (one rig, like the peer)
  int frames = 64;      // frames per window (a multiple of the config's downsample)
  int joints = 24;      // joints of the binary-tree rig
  int threads = 2;      // LibTorch intra-op threads
  int steps = 3;        // timed steps after one warm-up, for training and for tokenization
  uint64_t seed = 0;    // weights and synthetic data
  std::string profile;  // non-empty: profile `steps` more training steps, write the table here
};

const std::vector<OptionSpec>& BenchOptionSpecs() {
  static const std::vector<OptionSpec> specs = {
      {"--config", "", "YAML", "tokenizer config (required), e.g. configs/tokenizer/small.yaml"},
      {"--batch", "", "B", "windows per step (default 8)"},
      {"--frames", "", "T", "frames per window (default 64)"},
      {"--joints", "", "J", "joints of the binary-tree rig (default 24)"},
      {"--threads", "", "N", "LibTorch threads (default 2)"},
      {"--steps", "", "N", "timed steps after one warm-up (default 3)"},
      {"--seed", "", "S", "seed of the weights and the synthetic batch (default 0)"},
      {"--profile", "", "FILE",
       "also profile N training steps and N tokenizations; write the op tables (Markdown) to FILE"},
  };
  return specs;
}

void PrintUsage(std::ostream& out) {
  out << "usage: anyrig bench tokenizer --config C [--batch 8 --frames 64 --joints 24 "
         "--threads 2 --steps 3] [--profile FILE]\n"
         "  training-step and tokenization throughput on a synthetic batch shaped like the\n"
         "  Python peer's (../shared/bench/peer_sata.py); prints one JSON line\n\noptions:\n";
  anyrig::app::PrintOptions(out, BenchOptionSpecs());
}

bool ParseInt(const ParsedArgs& p, const std::string& name, long long lo, long long hi,
              long long* out) {
  if (!p.Has(name) || anyrig::app::ParseInteger(p.Get(name), lo, hi, out)) return true;
  std::cerr << "anyrig bench tokenizer: " << name << " needs an integer in [" << lo << ", " << hi
            << "], got '" << p.Get(name) << "'\n";
  return false;
}

// ---- The synthetic batch. ----

struct SyntheticBatch {
  torch::Tensor raw;    // [B, T, J, 26] raw F_m
  tok::RigTensors rig;  // binary tree, parents[i] = (i - 1) / 2
};

// A binary-tree rig of `joints` joints with the edge layout of skeleton/features.h (edge 2k =
// parent -> child, 2k+1 = child -> parent of the k-th non-root joint, features [depth of the
// child, 1 / (1 + depth)]), random small offsets, random static input and joint embeddings.
// No joint below the root carries a translation channel (as on most captured rigs).
tok::RigTensors BinaryTreeRig(int joints, int text_dim, at::Generator& gen) {
  std::vector<int> parents(joints, -1), depth(joints, 0);
  std::vector<int> source, target;
  std::vector<double> edge_features;
  for (int j = 1; j < joints; ++j) {
    parents[j] = (j - 1) / 2;
    depth[j] = depth[parents[j]] + 1;
    const double d = depth[j];
    source.insert(source.end(), {parents[j], j});
    target.insert(target.end(), {j, parents[j]});
    edge_features.insert(edge_features.end(), {d, 1.0 / (1.0 + d), d, 1.0 / (1.0 + d)});
  }
  auto doubles = [](const torch::Tensor& t) {
    const torch::Tensor c = t.to(torch::kDouble).contiguous();
    return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
  };
  const std::vector<double> offsets = doubles(0.1 * torch::randn({joints, 3}, gen));
  const std::vector<double> static_input = doubles(torch::randn({joints, 6}, gen));
  const torch::Tensor text = torch::randn({joints, text_dim}, gen).contiguous();
  const std::vector<float> text_values(text.data_ptr<float>(),
                                       text.data_ptr<float>() + text.numel());
  return tok::MakeRigTensors(parents, offsets, std::vector<bool>(joints, false), source, target,
                             edge_features, static_input, text_values, text_dim);
}

SyntheticBatch MakeSyntheticBatch(const BenchOptions& o, int text_dim) {
  auto gen = at::make_generator<at::CPUGeneratorImpl>(o.seed + 1);
  SyntheticBatch b;
  b.rig = BinaryTreeRig(o.joints, text_dim, gen);
  b.raw = torch::randn({o.batch, o.frames, o.joints, anyrig::kDynamicFeatureDim}, gen);
  // contact flags are 0 or 1, as the feature extractor writes them
  b.raw.select(-1, anyrig::kFeatureC)
      .copy_(torch::rand({o.batch, o.frames, o.joints}, gen).gt(0.5).to(torch::kFloat));
  return b;
}

// Mean 0, std 1: normalisation leaves the synthetic features as they are.
anyrig::FeatureStats NeutralStats() {
  anyrig::FeatureStats s;
  s.dynamic_mean.assign(anyrig::kDynamicFeatureDim, 0.0);
  s.dynamic_std.assign(anyrig::kDynamicFeatureDim, 1.0);
  s.dynamic_count.assign(anyrig::kDynamicFeatureDim, 0.0);
  s.static_mean.assign(anyrig::kStaticFeatureDim, 0.0);
  s.static_std.assign(anyrig::kStaticFeatureDim, 1.0);
  s.static_count.assign(anyrig::kStaticFeatureDim, 0.0);
  return s;
}

// ---- One training step, as train/trainer.cc does it. ----

// Wall seconds of each part of the training step, summed over the steps run.
struct StepPhases {
  double forward = 0;    // zero grads, normalise, encode, quantize, decode, losses
  double encode = 0;     // ... of which: zero grads, normalise, encode
  double quantize = 0;   //   residual quantizer (or VAE sampling)
  double decode = 0;     //   decode
  double loss = 0;       //   ReconstructionLoss (FK included) + regulariser
  double backward = 0;   // loss.backward() and reading the loss
  double optimizer = 0;  // clip_grad_norm_ + Adam
  double codebook = 0;   // merge of the statistics + ApplyUpdate (rvq only)
  double total() const { return forward + backward + optimizer + codebook; }
};

// Minor page faults of the process so far: fresh memory the allocator takes from the kernel.
int64_t MinorFaults() {
  struct rusage usage;
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// One step on `batch`: the work of RunBatches (one sub-batch, all quantizer layers active),
// clip_grad_norm_, Adam and ApplyUpdate. Each phase is a profiler user scope.
double TrainStep(tok::TokenizerModel& model, anyrig::train::Adam& adam, const SyntheticBatch& batch,
                 int64_t step, StepPhases* phases) {
  const tok::TokenizerConfig& cfg = model.config();
  const bool rvq = cfg.bottleneck.kind == "rvq";
  const auto t0 = Clock::now();
  Clock::time_point te, tq, td;
  torch::Tensor loss;
  tok::CodebookStatistics statistics;
  {
    RECORD_USER_SCOPE("bench::forward");
    for (const torch::Tensor& p : adam.params()) {
      if (p.grad().defined()) p.mutable_grad().zero_();
    }
    const int64_t B = batch.raw.size(0);
    const torch::Tensor input = model.NormalizeInput(batch.raw, batch.rig);
    tok::EncodeResult enc = model.network->Encode(input, batch.rig);
    torch::Tensor latent = enc.latent, reg;
    te = Clock::now();
    if (rvq) {
      const int64_t Tq = latent.size(1), L = latent.size(2);
      tok::QuantizeResult q = model.network->quantizer()->forward(
          latent.reshape({B * Tq, L}), cfg.bottleneck.layers, /*collect=*/true);
      latent = q.quantized.view({B, Tq, L});
      reg = cfg.bottleneck.commitment * q.commitment;
      q.commitment.item<double>();  // the trainer logs it
      statistics = std::move(q.statistics);
    } else {
      auto noise = at::make_generator<at::CPUGeneratorImpl>(step);
      latent = enc.latent + torch::exp(0.5 * enc.logvar) *
                                torch::randn(enc.latent.sizes(), noise, torch::kFloat);
      const torch::Tensor kl =
          -0.5 * (1 + enc.logvar - enc.latent.pow(2) - enc.logvar.exp()).mean();
      reg = cfg.bottleneck.kl_weight * kl;
      kl.item<double>();
    }
    tq = Clock::now();
    const torch::Tensor output = model.network->Decode(latent, batch.rig);
    td = Clock::now();
    anyrig::train::LossTerms terms =
        anyrig::train::ReconstructionLoss(model, batch.raw, input, output, batch.rig);
    loss = terms.total + reg;
  }
  const auto t1 = Clock::now();
  double loss_value = 0;
  {
    RECORD_USER_SCOPE("bench::backward");
    loss.backward();
    loss_value = loss.item<double>();
  }
  const auto t2 = Clock::now();
  {
    RECORD_USER_SCOPE("bench::optimizer");
    torch::nn::utils::clip_grad_norm_(adam.params(), cfg.train.grad_clip);
    adam.Step(cfg.train.lr, step);
  }
  const auto t3 = Clock::now();
  if (rvq) {
    RECORD_USER_SCOPE("bench::codebook");
    // what the trainer's Merge does with one sub-batch
    tok::CodebookStatistics merged;
    merged.counts = statistics.counts.clone();
    merged.sums = statistics.sums.clone();
    merged.samples = torch::cat({statistics.samples}, 1);
    model.network->quantizer()->ApplyUpdate(
        merged, at::make_generator<at::CPUGeneratorImpl>(1000003 * (step + 1)));
  }
  const auto t4 = Clock::now();
  if (phases != nullptr) {
    phases->forward += Seconds(t0, t1);
    phases->encode += Seconds(t0, te);
    phases->quantize += Seconds(te, tq);
    phases->decode += Seconds(tq, td);
    phases->loss += Seconds(td, t1);
    phases->backward += Seconds(t1, t2);
    phases->optimizer += Seconds(t2, t3);
    phases->codebook += Seconds(t3, t4);
  }
  return loss_value;
}

// Tokenization of `input` (normalised [B, T, J, 26]): encoder and quantizer ids.
void TokenizeStep(tok::TokenizerModel& model, const torch::Tensor& input,
                  const tok::RigTensors& rig) {
  torch::NoGradGuard no_grad;
  const tok::EncodeResult enc = model.network->Encode(input, rig);
  if (model.config().bottleneck.kind != "rvq") return;
  const int64_t B = enc.latent.size(0), Tq = enc.latent.size(1), L = enc.latent.size(2);
  model.network->quantizer()->forward(enc.latent.reshape({B * Tq, L}),
                                      model.config().bottleneck.layers, /*collect=*/false);
}

// ---- The profile table. ----

struct OpTotals {
  int64_t calls = 0;
  int64_t self_ns = 0;
  int64_t inclusive_ns = 0;
};

using ProfilerEvent = torch::autograd::profiler::KinetoEvent;

std::string ShapesText(const ProfilerEvent& e) {
  if (!e.hasShapes()) return "";
  std::ostringstream out;
  bool first = true;
  for (const std::vector<int64_t>& shape : e.shapes()) {
    if (shape.empty()) continue;  // scalars and non-tensor arguments
    out << (first ? "" : " ") << "[";
    for (size_t i = 0; i < shape.size(); ++i) out << (i ? "," : "") << shape[i];
    out << "]";
    first = false;
  }
  return out.str();
}

// Self time of every CPU op event: its duration minus that of the events directly inside it
// on the same thread (the profiler's events carry start and duration in microseconds; the
// nesting is rebuilt from them, as torch.autograd.profiler does).
void Accumulate(const std::vector<ProfilerEvent>& events, std::map<std::string, OpTotals>* by_name,
                std::map<std::pair<std::string, std::string>, OpTotals>* by_shape) {
  std::map<uint64_t, std::vector<const ProfilerEvent*>> by_thread;
  for (const ProfilerEvent& e : events) {
    if (e.deviceType() == c10::DeviceType::CPU) by_thread[e.startThreadId()].push_back(&e);
  }
  for (auto& [thread, list] : by_thread) {
    std::stable_sort(list.begin(), list.end(), [](const ProfilerEvent* a, const ProfilerEvent* b) {
      return a->startUs() != b->startUs() ? a->startUs() < b->startUs()
                                          : a->durationUs() > b->durationUs();
    });
    std::vector<int64_t> child_us(list.size(), 0);
    std::vector<size_t> open;  // indices of the enclosing events
    for (size_t i = 0; i < list.size(); ++i) {
      while (!open.empty() &&
             list[i]->startUs() >= list[open.back()]->startUs() + list[open.back()]->durationUs()) {
        open.pop_back();
      }
      if (!open.empty()) child_us[open.back()] += list[i]->durationUs();
      open.push_back(i);
    }
    for (size_t i = 0; i < list.size(); ++i) {
      const ProfilerEvent& e = *list[i];
      const int64_t duration_ns = 1000 * static_cast<int64_t>(e.durationUs());
      const int64_t self_ns = std::max<int64_t>(0, duration_ns - 1000 * child_us[i]);
      const std::string name = e.name();
      OpTotals& t = (*by_name)[name];
      ++t.calls;
      t.self_ns += self_ns;
      t.inclusive_ns += duration_ns;
      if (name.rfind("aten::", 0) == 0) {
        OpTotals& s = (*by_shape)[{name, ShapesText(e)}];
        ++s.calls;
        s.self_ns += self_ns;
        s.inclusive_ns += duration_ns;
      }
    }
  }
}

std::string Fixed(double v, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, v);
  return buffer;
}

template <typename Key>
std::vector<std::pair<Key, OpTotals>> BySelfTime(const std::map<Key, OpTotals>& totals) {
  std::vector<std::pair<Key, OpTotals>> rows(totals.begin(), totals.end());
  std::stable_sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) {
    return a.second.self_ns > b.second.self_ns;
  });
  return rows;
}

// The op tables of a profile: every op by self time, then the top 40 ATen calls by op and
// input shapes; per `unit` (one of `runs` runs that took `wall` seconds in all).
std::string OpTables(const std::map<std::string, OpTotals>& by_name,
                     const std::map<std::pair<std::string, std::string>, OpTotals>& by_shape,
                     int runs, double wall, const std::string& unit) {
  std::ostringstream out;
  const double n = runs;
  out << "\n| op | calls | self CPU ms (" << runs << " " << unit << "s) | self ms/" << unit
      << " | % of " << unit << " | inclusive ms/" << unit << " |\n|---|---:|---:|---:|---:|---:|\n";
  for (const auto& [name, t] : BySelfTime(by_name)) {
    if (t.self_ns < 1000 * runs) break;  // under 1 us per run
    out << "| `" << name << "` | " << t.calls << " | " << Fixed(t.self_ns / 1e6, 2) << " | "
        << Fixed(t.self_ns / 1e6 / n, 2) << " | " << Fixed(100.0 * t.self_ns / 1e9 / wall, 1)
        << " | " << Fixed(t.inclusive_ns / 1e6 / n, 2) << " |\n";
  }
  out << "\nTop 40 ATen calls by op and input shapes:\n\n"
         "| op | input shapes | calls/" << unit << " | self ms/" << unit << " | % of " << unit
      << " |\n|---|---|---:|---:|---:|\n";
  int shown = 0;
  for (const auto& [key, t] : BySelfTime(by_shape)) {
    if (++shown > 40) break;
    out << "| `" << key.first << "` | " << key.second << " | " << Fixed(t.calls / n, 1) << " | "
        << Fixed(t.self_ns / 1e6 / n, 2) << " | " << Fixed(100.0 * t.self_ns / 1e9 / wall, 1)
        << " |\n";
  }
  return out.str();
}

// Starts the LibTorch profiler on CPU ops with their input shapes (StopProfiler ends it).
void StartProfiler() {
  namespace prof = torch::autograd::profiler;
  namespace impl = torch::profiler::impl;
  const impl::ProfilerConfig config(impl::ProfilerState::KINETO, /*report_input_shapes=*/true);
  const std::set<impl::ActivityType> activities = {impl::ActivityType::CPU};
  prof::prepareProfiler(config, activities);
  prof::enableProfiler(config, activities);
}

// What a profile recorded: self and inclusive time by op, and by op and input shapes.
struct ProfileTotals {
  std::map<std::string, OpTotals> by_name;
  std::map<std::pair<std::string, std::string>, OpTotals> by_shape;
  int64_t recorded_ns = 0;  // self time of every op, summed
};

ProfileTotals StopProfiler() {
  const std::unique_ptr<torch::autograd::profiler::ProfilerResult> result =
      torch::autograd::profiler::disableProfiler();
  ProfileTotals totals;
  Accumulate(result->events(), &totals.by_name, &totals.by_shape);
  for (const auto& [name, t] : totals.by_name) totals.recorded_ns += t.self_ns;
  return totals;
}

// Runs o.steps more training steps under the LibTorch profiler (CPU ops, input shapes); the
// Markdown tables. `plain` holds the phases of the unprofiled steps.
std::string ProfileTrainSteps(tok::TokenizerModel& model, anyrig::train::Adam& adam,
                              const SyntheticBatch& batch, const BenchOptions& o,
                              int64_t first_step, const StepPhases& plain) {
  StartProfiler();
  StepPhases phases;
  const int64_t faults_before = MinorFaults();
  const auto start = Clock::now();
  for (int i = 0; i < o.steps; ++i) TrainStep(model, adam, batch, first_step + i, &phases);
  const double wall = Seconds(start, Clock::now());
  const int64_t faults = MinorFaults() - faults_before;
  const ProfileTotals totals = StopProfiler();

  std::ostringstream out;  // written whole at the end (WriteFileAtomically)
  const double n = o.steps, wall_ms = 1e3 * wall / n;
  out << "Profile of " << o.steps << " training steps (LibTorch " << TORCH_VERSION
      << " profiler, CPU ops, " << at::get_num_threads() << " threads, batch " << o.batch << " x "
      << o.frames << " frames x " << o.joints << " joints, config " << model.config().name
      << ", width " << model.config().model.width << ").\n"
      << "Profiled step " << Fixed(wall_ms, 1) << " ms (unprofiled "
      << Fixed(1e3 * plain.total() / n, 1) << " ms); ops cover "
      << Fixed(100.0 * totals.recorded_ns / 1e9 / wall, 1) << "% of it; "
      << Fixed(static_cast<double>(faults) / n, 0)
      << " minor page faults per step. Self time = the op's time minus that of the ops it "
         "called (wall time on the calling thread, intra-op worker threads included); rows "
         "`bench::*` are the code between ops in that phase, `autograd::engine::*` and "
         "`*Backward0` the autograd engine around the backward kernels.\n\n";
  out << "| phase | unprofiled ms/step | profiled ms/step |\n|---|---:|---:|\n";
  const std::pair<const char*, std::pair<double, double>> phase_rows[] = {
      {"forward (normalise, encode, quantize, decode, losses)", {plain.forward, phases.forward}},
      {"&nbsp;&nbsp;normalise + encode", {plain.encode, phases.encode}},
      {"&nbsp;&nbsp;quantize", {plain.quantize, phases.quantize}},
      {"&nbsp;&nbsp;decode", {plain.decode, phases.decode}},
      {"&nbsp;&nbsp;losses (FK included)", {plain.loss, phases.loss}},
      {"backward", {plain.backward, phases.backward}},
      {"clip_grad_norm_ + Adam", {plain.optimizer, phases.optimizer}},
      {"codebook EMA update", {plain.codebook, phases.codebook}},
      {"step", {plain.total(), phases.total()}}};
  for (const auto& [label, v] : phase_rows) {
    out << "| " << label << " | " << Fixed(1e3 * v.first / n, 1) << " | "
        << Fixed(1e3 * v.second / n, 1) << " |\n";
  }
  out << OpTables(totals.by_name, totals.by_shape, o.steps, wall, "step");
  return out.str();
}

// Runs o.steps tokenizations (encoder + quantizer, as TokenizeStep) under the profiler; the
// Markdown tables. `plain_seconds` is the unprofiled time of one.
std::string ProfileTokenizeSteps(tok::TokenizerModel& model, const torch::Tensor& input,
                                 const tok::RigTensors& rig, const BenchOptions& o,
                                 double plain_seconds) {
  StartProfiler();
  const auto start = Clock::now();
  for (int i = 0; i < o.steps; ++i) TokenizeStep(model, input, rig);
  const double wall = Seconds(start, Clock::now());
  const ProfileTotals totals = StopProfiler();
  std::ostringstream out;
  out << "Profile of " << o.steps << " tokenizations of the same batch (encoder + quantizer, "
      << "no autograd). Profiled " << Fixed(1e3 * wall / o.steps, 1) << " ms each (unprofiled "
      << Fixed(1e3 * plain_seconds, 1) << " ms); ops cover "
      << Fixed(100.0 * totals.recorded_ns / 1e9 / wall, 1) << "% of it.\n";
  out << OpTables(totals.by_name, totals.by_shape, o.steps, wall, "tokenization");
  return out.str();
}

// ---- The command. ----

int RunBenchTokenizer(const BenchOptions& o) {
  auto config = tok::LoadTokenizerConfig(o.config);
  if (!config.ok()) {
    std::cerr << "anyrig bench tokenizer: " << config.status().message() << "\n";
    return kExitInput;
  }
  const int downsample = config->bottleneck.downsample;
  if (o.frames % downsample != 0 || o.frames > config->model.max_frames) {
    std::cerr << "anyrig bench tokenizer: --frames " << o.frames << " must be a multiple of "
              << downsample << " (bottleneck.downsample) and at most " << config->model.max_frames
              << " (model.max_frames) for " << o.config << "\n";
    return kExitUsage;
  }
  anyrig::text::SetTorchThreads(o.threads);
  tok::TokenizerModel model(*config, NeutralStats(), o.seed);
  const SyntheticBatch batch = MakeSyntheticBatch(o, config->model.text_dim);
  anyrig::train::Adam adam(model.network->named_parameters(), config->train.adam_beta1,
                           config->train.adam_beta2);

  model.network->train();
  TrainStep(model, adam, batch, 0, nullptr);  // warm-up; also the codebooks' data init
  StepPhases phases;
  const int64_t faults_before = MinorFaults();
  for (int i = 0; i < o.steps; ++i) TrainStep(model, adam, batch, 1 + i, &phases);
  const double step_seconds = phases.total() / o.steps;
  const double faults_per_step = static_cast<double>(MinorFaults() - faults_before) / o.steps;

  model.network->eval();
  torch::Tensor input;
  {
    torch::NoGradGuard no_grad;
    input = model.NormalizeInput(batch.raw, batch.rig);
  }
  TokenizeStep(model, input, batch.rig);  // warm-up
  const auto t0 = Clock::now();
  for (int i = 0; i < o.steps; ++i) TokenizeStep(model, input, batch.rig);
  const double tokenize_seconds = Seconds(t0, Clock::now());

  if (!o.profile.empty()) {
    const std::string tokenize_tables =
        ProfileTokenizeSteps(model, input, batch.rig, o, tokenize_seconds / o.steps);
    model.network->train();
    const std::string train_tables = ProfileTrainSteps(model, adam, batch, o, 1 + o.steps, phases);
    const anyrig::Status s = anyrig::WriteFileAtomically(
        o.profile, train_tables + "\n### Tokenization\n\n" + tokenize_tables);
    if (!s.ok()) {
      std::cerr << "anyrig bench tokenizer: " << s.message() << "\n";
      return kExitInput;
    }
  }

  int64_t buffers = 0;
  for (const auto& b : model.network->named_buffers()) {
    if (b.key() != "positions") buffers += b.value().numel();
  }
  const double fwd_gflop = tok::ForwardFlopsPerWindow(*config, o.frames, o.joints) / 1e9;
  const double windows_per_s = o.batch / step_seconds;
  const double n = o.steps;
  std::cout << "{\"impl\": \"anyrig-cpp\", \"torch\": \"" << TORCH_VERSION << "\", \"config\": \""
            << config->name << "\", \"threads\": " << at::get_num_threads()
            << ", \"fused_attention\": " << (tok::FusedAttentionAvailable() ? "true" : "false")
            << ", \"width\": " << config->model.width << ", \"batch\": " << o.batch
            << ", \"frames\": " << o.frames << ", \"joints\": " << o.joints
            << ", \"steps\": " << o.steps << ", \"params\": " << model.ParameterCount()
            << ", \"codebook_values\": " << buffers
            << ", \"fwd_gflop_per_window\": " << Fixed(fwd_gflop, 3)
            << ", \"train_windows_per_s\": " << Fixed(windows_per_s, 3)
            << ", \"tokenize_frames_per_s\": "
            << Fixed(n * o.batch * o.frames / tokenize_seconds, 1)
            << ", \"train_gflop_per_s\": " << Fixed(3 * fwd_gflop * windows_per_s, 2)
            << ", \"train_gflop_per_s_is\": \"estimate: 3 x forward matmul FLOPs x windows/s\""
            << ", \"train_step_ms\": " << Fixed(1e3 * step_seconds, 1)
            << ", \"forward_ms\": " << Fixed(1e3 * phases.forward / n, 1)
            << ", \"backward_ms\": " << Fixed(1e3 * phases.backward / n, 1)
            << ", \"optimizer_ms\": " << Fixed(1e3 * phases.optimizer / n, 1)
            << ", \"codebook_ms\": " << Fixed(1e3 * phases.codebook / n, 1)
            << ", \"page_faults_per_step\": " << Fixed(faults_per_step, 0)
            << ", \"tokenize_ms\": " << Fixed(1e3 * tokenize_seconds / n, 1) << "}" << std::endl;
  return 0;
}

int RunBench(const std::vector<std::string>& args) {
  if (args.size() < 2 || args[1] == "--help" || args[1] == "-h") {
    PrintUsage(args.size() < 2 ? std::cerr : std::cout);
    return args.size() < 2 ? kExitUsage : 0;
  }
  if (args[1] != "tokenizer") {
    std::cerr << "anyrig bench: unknown benchmark '" << args[1] << "' (tokenizer)\n";
    return kExitUsage;
  }
  auto parsed = anyrig::app::ParseArgs(args, 2, BenchOptionSpecs());
  if (!parsed.ok()) {
    std::cerr << "anyrig bench tokenizer: " << parsed.status().message() << "\n";
    return kExitUsage;
  }
  if (parsed->help) {
    PrintUsage(std::cout);
    return 0;
  }
  if (!parsed->positional.empty()) {
    std::cerr << "anyrig bench tokenizer: unexpected argument '" << parsed->positional[0]
              << "' (see --help)\n";
    return kExitUsage;
  }
  if (!parsed->Has("--config")) {
    std::cerr << "anyrig bench tokenizer: --config is required (see --help)\n";
    return kExitUsage;
  }
  BenchOptions o;
  o.config = parsed->Get("--config");
  o.profile = parsed->Get("--profile");
  long long batch = o.batch, frames = o.frames, joints = o.joints, threads = o.threads,
            steps = o.steps, seed = 0;
  if (!ParseInt(*parsed, "--batch", 1, 4096, &batch) ||
      !ParseInt(*parsed, "--frames", 1, 100000, &frames) ||
      !ParseInt(*parsed, "--joints", 1, 4096, &joints) ||
      !ParseInt(*parsed, "--threads", 1, 1024, &threads) ||
      !ParseInt(*parsed, "--steps", 1, 1000000, &steps) ||
      !ParseInt(*parsed, "--seed", 0, (1LL << 62), &seed)) {
    return kExitUsage;
  }
  if (parsed->Has("--profile") && o.profile.empty()) {
    std::cerr << "anyrig bench tokenizer: --profile needs a file name\n";
    return kExitUsage;
  }
  o.batch = static_cast<int>(batch);
  o.frames = static_cast<int>(frames);
  o.joints = static_cast<int>(joints);
  o.threads = static_cast<int>(threads);
  o.steps = static_cast<int>(steps);
  o.seed = static_cast<uint64_t>(seed);
  return RunBenchTokenizer(o);
}

const anyrig::app::CommandRegistration kBench{
    "bench", "training and tokenization throughput of the tokenizer (one JSON line)", RunBench};

}  // namespace
