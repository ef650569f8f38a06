// `anyrig train tokenizer` and `anyrig model info`: the training loop and model sizes.
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "app/cli_args.h"
#include "app/command.h"
#include "text/sentence_encoder.h"
#include "tokenizer/config.h"
#include "tokenizer/model.h"
#include "tokenizer/network.h"
#include "train/corpus.h"
#include "train/trainer.h"

namespace {

using anyrig::app::OptionSpec;
using anyrig::app::ParsedArgs;

constexpr int kExitInput = 1, kExitUsage = 2;

const std::vector<OptionSpec>& TrainOptions() {
  static const std::vector<OptionSpec> specs = {
      {"--config", "", "YAML", "model and training config (required), e.g. configs/tokenizer/small.yaml"},
      {"--out", "", "DIR", "output folder: checkpoint.h5, model.h5, train.log (required)"},
      {"--steps", "", "N", "total steps (default: the config's train.steps)"},
      {"--batch", "", "B", "global windows per step (default: the config's train.batch)"},
      {"--seed", "", "S", "seed of the initial weights and of every random draw (default 0)"},
      {"--resume", "", "", "continue from DIR/checkpoint.h5 (bit-for-bit)"},
      {"--init-from", "", "MODEL", "start from this model's weights and statistics"},
      {"--threads", "", "T", "LibTorch threads (default 2)"},
      {"--manifest", "", "FILE", "manifest.jsonl (default " + anyrig::train::DefaultManifest() + ")"},
      {"--data", "", "DIR", "train on every .bvh file in DIR instead of a manifest"},
      {"--cache", "", "FILE", "feature cache (default DIR/corpus.h5)"},
      {"--profiles", "", "DIR", "rig profiles (default " + anyrig::train::DefaultProfilesDir() + ")"},
      {"--max-minutes", "", "M", "stop with a checkpoint and model after M minutes"},
      {"--validation-split", "", "S", "manifest split to validate on (default test; 'none')"},
      {"--half", "", "", "write model.h5 with float16 weights"},
      {"--quiet", "", "", "no progress lines on stderr"},
  };
  return specs;
}

bool ParseInt(const ParsedArgs& p, const std::string& name, long long lo, long long* out) {
  if (!p.Has(name)) return true;
  try {
    size_t used = 0;
    const std::string v = p.Get(name);
    const long long x = std::stoll(v, &used);
    if (used == v.size() && x >= lo) {
      *out = x;
      return true;
    }
  } catch (const std::exception&) {
  }
  std::cerr << "anyrig: " << name << " needs an integer >= " << lo << ", got '" << p.Get(name) << "'\n";
  return false;
}

int RunTrain(const std::vector<std::string>& args) {
  if (args.size() < 2 || args[1] == "--help" || args[1] == "-h") {
    std::cout << "usage: anyrig train tokenizer --config C --out DIR [options]\n\noptions:\n";
    anyrig::app::PrintOptions(std::cout, TrainOptions());
    return args.size() < 2 ? kExitUsage : 0;
  }
  if (args[1] != "tokenizer") {
    std::cerr << "anyrig train: unknown model '" << args[1] << "' (tokenizer)\n";
    return kExitUsage;
  }
  auto parsed = anyrig::app::ParseArgs(args, 2, TrainOptions());
  if (!parsed.ok()) {
    std::cerr << "anyrig train tokenizer: " << parsed.status().message() << "\n";
    return kExitUsage;
  }
  if (parsed->help) {
    std::cout << "usage: anyrig train tokenizer --config C --out DIR [options]\n\noptions:\n";
    anyrig::app::PrintOptions(std::cout, TrainOptions());
    return 0;
  }
  if (!parsed->Has("--config") || !parsed->Has("--out")) {
    std::cerr << "anyrig train tokenizer: --config and --out are required\n";
    return kExitUsage;
  }
  anyrig::train::TrainTokenizerOptions o;
  o.config = parsed->Get("--config");
  o.out_dir = parsed->Get("--out");
  long long steps = -1, batch = -1, seed = 0, threads = 2;
  if (!ParseInt(*parsed, "--steps", 0, &steps) || !ParseInt(*parsed, "--batch", 1, &batch) ||
      !ParseInt(*parsed, "--seed", 0, &seed) || !ParseInt(*parsed, "--threads", 1, &threads)) {
    return kExitUsage;
  }
  o.steps = steps;
  o.batch = static_cast<int>(batch);
  o.seed = static_cast<uint64_t>(seed);
  o.threads = static_cast<int>(threads);
  o.resume = parsed->Has("--resume");
  o.init_from = parsed->Get("--init-from");
  o.half_model = parsed->Has("--half");
  o.quiet = parsed->Has("--quiet");
  if (parsed->Has("--max-minutes")) {
    try {
      o.max_minutes = std::stod(parsed->Get("--max-minutes"));
    } catch (const std::exception&) {
      std::cerr << "anyrig train tokenizer: --max-minutes needs a number\n";
      return kExitUsage;
    }
  }
  if (parsed->Has("--data")) {
    o.corpus.folder = parsed->Get("--data");
    o.validation_split = "";
  } else {
    o.corpus.manifest = parsed->Get("--manifest", anyrig::train::DefaultManifest());
  }
  const std::string vs = parsed->Get("--validation-split", "test");
  if (!parsed->Has("--data")) o.validation_split = vs == "none" ? "" : vs;
  if (o.validation_split == "zeroshot" || o.validation_split == "cross") {
    // validation only reads these clips; they never enter the training windows
  }
  o.corpus.cache = parsed->Get("--cache");
  o.corpus.profiles_dir = parsed->Get("--profiles");
  const std::string log_path = o.out_dir + "/train.log";
  std::ofstream log;
  {
    anyrig::Status made = anyrig::Status::Ok();
    std::string cmd = "mkdir -p '" + o.out_dir + "'";
    if (std::system(cmd.c_str()) != 0) {
      std::cerr << "anyrig train tokenizer: cannot create " << o.out_dir << "\n";
      return kExitInput;
    }
  }
  log.open(log_path, std::ios::app);
  if (!log) {
    std::cerr << "anyrig train tokenizer: cannot write " << log_path << "\n";
    return kExitInput;
  }
  log << "command:";
  for (const std::string& a : args) log << " " << a;
  log << "\n";
  const anyrig::Status s = anyrig::train::TrainTokenizer(o, log);
  if (!s.ok()) {
    log << "error: " << s.message() << "\n";
    std::cerr << "anyrig train tokenizer: " << s.message() << "\n";
    return kExitInput;
  }
  return 0;
}

// `anyrig model export CHECKPOINT.h5 -o MODEL.h5 [--half]`: a model file (no optimizer
// state) from a checkpoint, e.g. to ship the last checkpoint of a run that was stopped.
int RunExport(const std::vector<std::string>& args) {
  const std::vector<OptionSpec> specs = {{"-o", "-o", "MODEL.h5", "output model (required)"},
                                         {"--half", "", "", "store network weights as float16"}};
  auto parsed = anyrig::app::ParseArgs(args, 2, specs);
  if (!parsed.ok() || parsed->positional.size() != 1 || !parsed->Has("-o")) {
    std::cerr << "usage: anyrig model export CHECKPOINT.h5 -o MODEL.h5 [--half]\n";
    return kExitUsage;
  }
  anyrig::tokenizer::TrainingState state;
  auto model = anyrig::tokenizer::LoadTokenizerModel(parsed->positional[0], &state);
  if (!model.ok()) {
    std::cerr << "anyrig model export: " << model.status().message() << "\n";
    return kExitInput;
  }
  const anyrig::Status s = anyrig::tokenizer::SaveTokenizerModel(
      parsed->Get("-o"), **model, nullptr, parsed->Has("--half"),
      {{"trained_steps", std::to_string(state.step)}});
  if (!s.ok()) {
    std::cerr << "anyrig model export: " << s.message() << "\n";
    return kExitInput;
  }
  std::cerr << "wrote " << parsed->Get("-o") << " (step " << state.step << ")\n";
  return 0;
}

int RunModel(const std::vector<std::string>& args) {
  if (args.size() >= 2 && args[1] == "export") return RunExport(args);
  if (args.size() < 3 || args[1] != "info") {
    std::cout << "usage: anyrig model info CONFIG.yaml|MODEL.h5 [--frames 64] [--joints 24]\n"
                 "  parameters, codebook size, forward GFLOP per window (and a model's hash)\n"
                 "       anyrig model export CHECKPOINT.h5 -o MODEL.h5 [--half]\n"
                 "  a model file without optimizer state\n";
    return args.size() >= 2 && (args[1] == "--help" || args[1] == "-h") ? 0 : kExitUsage;
  }
  const std::vector<OptionSpec> specs = {{"--frames", "", "N", "window frames (default 64)"},
                                         {"--joints", "", "N", "rig joints (default 24)"}};
  auto parsed = anyrig::app::ParseArgs(args, 2, specs);
  if (!parsed.ok() || parsed->positional.size() != 1) {
    std::cerr << "anyrig model info: needs one CONFIG.yaml or MODEL.h5\n";
    return kExitUsage;
  }
  long long frames = 64, joints = 24;
  if (!ParseInt(*parsed, "--frames", 1, &frames) || !ParseInt(*parsed, "--joints", 1, &joints)) {
    return kExitUsage;
  }
  const std::string path = parsed->positional[0];
  anyrig::tokenizer::TokenizerConfig config;
  std::unique_ptr<anyrig::tokenizer::TokenizerModel> model;
  const bool is_yaml = path.size() > 5 && (path.substr(path.size() - 5) == ".yaml" ||
                                           path.substr(path.size() - 4) == ".yml");
  if (is_yaml) {
    auto c = anyrig::tokenizer::LoadTokenizerConfig(path);
    if (!c.ok()) {
      std::cerr << "anyrig model info: " << c.status().message() << "\n";
      return kExitInput;
    }
    config = *c;
    anyrig::FeatureStats stats;
    stats.dynamic_mean.assign(26, 0.0);
    stats.dynamic_std.assign(26, 1.0);
    stats.dynamic_count.assign(26, 0.0);
    stats.static_mean.assign(6, 0.0);
    stats.static_std.assign(6, 1.0);
    stats.static_count.assign(6, 0.0);
    model = std::make_unique<anyrig::tokenizer::TokenizerModel>(config, stats, 0);
  } else {
    auto m = anyrig::tokenizer::LoadTokenizerModel(path);
    if (!m.ok()) {
      std::cerr << "anyrig model info: " << m.status().message() << "\n";
      return kExitInput;
    }
    model = std::move(m).value();
    config = model->config();
  }
  int64_t buffers = 0;
  for (const auto& b : model->network->named_buffers()) {
    if (b.key() != "positions") buffers += b.value().numel();
  }
  const double gflop = anyrig::tokenizer::ForwardFlopsPerWindow(config, static_cast<int>(frames),
                                                                 static_cast<int>(joints)) / 1e9;
  std::cout << "config: " << config.name << "\n"
            << "bottleneck: " << config.bottleneck.kind << "\n"
            << "width: " << config.model.width << "\n"
            << "parameters: " << model->ParameterCount() << "\n"
            << "codebook_values: " << buffers << "\n"
            << "forward_gflop_per_window: " << gflop << " (" << frames << " frames, " << joints
            << " joints)\n";
  if (!is_yaml) std::cout << "hash: " << model->Hash() << "\n";
  return 0;
}

const anyrig::app::CommandRegistration kTrain{"train", "train the tokenizer", RunTrain};
const anyrig::app::CommandRegistration kModel{"model", "model sizes: parameters, GFLOP per window",
                                              RunModel};

}  // namespace
