// `anyrig train tokenizer|generator` and `anyrig model info|export`: the training loops and
// model sizes.
#include <filesystem>
#include <fstream>
#include <map>
#include <iostream>
#include <string>
#include <vector>

#include "app/cli_args.h"
#include "app/command.h"
#include "generator/model.h"
#include "text/sentence_encoder.h"
#include "tokenizer/config.h"
#include "tokenizer/hdf5_io.h"
#include "tokenizer/model.h"
#include "tokenizer/network.h"
#include "train/corpus.h"
#include "train/generator_trainer.h"
#include "train/motion_codec.h"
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

// out_dir/train.log, appended, starting with the command line.
bool OpenLog(const std::string& out_dir, const std::vector<std::string>& args,
             const std::string& who, std::ofstream* log) {
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::cerr << who << ": cannot create " << out_dir << ": " << ec.message() << "\n";
    return false;
  }
  const std::string path = out_dir + "/train.log";
  log->open(path, std::ios::app);
  if (!*log) {
    std::cerr << who << ": cannot write " << path << "\n";
    return false;
  }
  *log << "command:";
  for (const std::string& a : args) *log << " " << a;
  *log << "\n";
  return true;
}

bool ParseMinutes(const ParsedArgs& p, const std::string& who, double* out) {
  if (!p.Has("--max-minutes")) return true;
  try {
    size_t used = 0;
    *out = std::stod(p.Get("--max-minutes"), &used);
    if (used == p.Get("--max-minutes").size() && *out > 0) return true;
  } catch (const std::exception&) {
  }
  std::cerr << who << ": --max-minutes needs a positive number\n";
  return false;
}

const std::vector<OptionSpec>& TrainGeneratorOptions() {
  static const std::vector<OptionSpec> specs = {
      {"--config", "", "YAML", "generator config (required), e.g. configs/generator/small.yaml"},
      {"--tokenizer", "", "MODEL", "the tokenizer whose tokens it learns (default " +
                                       anyrig::train::DefaultTokenizerPath() + ")"},
      {"--out", "", "DIR", "output folder: checkpoint.h5, model.h5, train.log (required)"},
      {"--steps", "", "N", "total steps (default: the config's train.steps)"},
      {"--batch", "", "B", "samples per step (default: the config's train.batch)"},
      {"--seed", "", "S", "seed of the initial weights and of every random draw (default 0)"},
      {"--resume", "", "", "continue from DIR/checkpoint.h5 (bit-for-bit)"},
      {"--init-from", "", "MODEL", "start from this generator's weights"},
      {"--threads", "", "T", "LibTorch threads (default 2)"},
      {"--manifest", "", "FILE", "manifest.jsonl with captions (default " +
                                     anyrig::train::DefaultManifest() + ")"},
      {"--cache", "", "FILE", "feature cache (default DIR/corpus.h5)"},
      {"--profiles", "", "DIR", "rig profiles (default " + anyrig::train::DefaultProfilesDir() + ")"},
      {"--max-minutes", "", "M", "stop with a checkpoint and model after M minutes"},
      {"--validation-split", "", "S", "manifest split to validate on (default test; 'none')"},
      {"--half", "", "", "write model.h5 with float16 weights"},
      {"--quiet", "", "", "no progress lines on stderr"},
  };
  return specs;
}

int RunTrainGenerator(const std::vector<std::string>& args) {
  const char who[] = "anyrig train generator";
  auto parsed = anyrig::app::ParseArgs(args, 2, TrainGeneratorOptions());
  if (!parsed.ok()) {
    std::cerr << who << ": " << parsed.status().message() << "\n";
    return kExitUsage;
  }
  if (parsed->help) {
    std::cout << "usage: anyrig train generator --config C --out DIR [options]\n\noptions:\n";
    anyrig::app::PrintOptions(std::cout, TrainGeneratorOptions());
    return 0;
  }
  if (!parsed->Has("--config") || !parsed->Has("--out")) {
    std::cerr << who << ": --config and --out are required\n";
    return kExitUsage;
  }
  anyrig::train::TrainGeneratorOptions o;
  o.config = parsed->Get("--config");
  o.tokenizer = parsed->Get("--tokenizer");
  o.out_dir = parsed->Get("--out");
  long long steps = -1, batch = -1, seed = 0, threads = 2;
  if (!ParseInt(*parsed, "--steps", 0, &steps) || !ParseInt(*parsed, "--batch", 1, &batch) ||
      !ParseInt(*parsed, "--seed", 0, &seed) || !ParseInt(*parsed, "--threads", 1, &threads) ||
      !ParseMinutes(*parsed, who, &o.max_minutes)) {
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
  o.corpus.manifest = parsed->Get("--manifest", anyrig::train::DefaultManifest());
  const std::string vs = parsed->Get("--validation-split", "test");
  o.validation_split = vs == "none" ? "" : vs;
  o.corpus.cache = parsed->Get("--cache");
  o.corpus.profiles_dir = parsed->Get("--profiles");
  std::ofstream log;
  if (!OpenLog(o.out_dir, args, who, &log)) return kExitInput;
  const anyrig::Status s = anyrig::train::TrainGenerator(o, log);
  if (!s.ok()) {
    log << "error: " << s.message() << "\n";
    std::cerr << who << ": " << s.message() << "\n";
    return kExitInput;
  }
  return 0;
}

int RunTrain(const std::vector<std::string>& args) {
  if (args.size() < 2 || args[1] == "--help" || args[1] == "-h") {
    std::cout << "usage: anyrig train tokenizer --config C --out DIR [options]\n"
                 "       anyrig train generator --config C --out DIR [options] (see --help)\n\n"
                 "tokenizer options:\n";
    anyrig::app::PrintOptions(std::cout, TrainOptions());
    return args.size() < 2 ? kExitUsage : 0;
  }
  if (args[1] == "generator") return RunTrainGenerator(args);
  if (args[1] != "tokenizer") {
    std::cerr << "anyrig train: unknown model '" << args[1] << "' (tokenizer or generator)\n";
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
  if (!ParseMinutes(*parsed, "anyrig train tokenizer", &o.max_minutes)) return kExitUsage;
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
  std::ofstream log;
  if (!OpenLog(o.out_dir, args, "anyrig train tokenizer", &log)) return kExitInput;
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

// A generator config (it has model.residual_layers) or model file (format anyrig-generator).
bool IsGenerator(const std::string& path) {
  if (path.size() > 3 && path.substr(path.size() - 3) == ".h5") {
    auto r = anyrig::tokenizer::Hdf5Reader::Open(path);
    if (!r.ok()) return false;
    auto format = (*r)->ReadString("", "format");
    return format.ok() && *format == "anyrig-generator";
  }
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.find("residual_layers:") != std::string::npos) return true;
  }
  return false;
}

int GeneratorInfo(const std::string& path) {
  std::unique_ptr<anyrig::generator::GeneratorModel> model;
  if (path.size() > 3 && path.substr(path.size() - 3) == ".h5") {
    auto m = anyrig::generator::LoadGeneratorModel(path);
    if (!m.ok()) {
      std::cerr << "anyrig model info: " << m.status().message() << "\n";
      return kExitInput;
    }
    model = std::move(m).value();
  } else {
    auto c = anyrig::generator::LoadGeneratorConfig(path);
    if (!c.ok()) {
      std::cerr << "anyrig model info: " << c.status().message() << "\n";
      return kExitInput;
    }
    model = std::make_unique<anyrig::generator::GeneratorModel>(
        *c, anyrig::generator::TokenVocabulary{}, 0);
  }
  std::map<std::string, int64_t> parts;
  for (const auto& p : model->network->named_parameters(true)) {
    const std::string& k = p.key();
    std::string part = "other";
    if (k.rfind("masked", 0) == 0 || k.rfind("token_embedding", 0) == 0) part = "masked_transformer";
    if (k.rfind("residual", 0) == 0 || k.rfind("layer_", 0) == 0) part = "residual_transformer";
    if (k.rfind("rig_", 0) == 0) part = "rig_encoder";
    if (k.rfind("text_proj", 0) == 0 || k == "null_text") part = "text_projection";
    if (k.rfind("length_head", 0) == 0) part = "length_estimator";
    parts[part] += p.value().numel();
  }
  const auto& v = model->vocabulary();
  std::cout << "config: " << model->config().name << "\n"
            << "kind: generator\n"
            << "width: " << model->config().model.width << "\n"
            << "parameters: " << model->ParameterCount() << "\n";
  for (const auto& [k, n] : parts) std::cout << "parameters_" << k << ": " << n << "\n";
  std::cout << "vocabulary: " << v.layers << " x " << v.codebook_size << " codes, "
            << v.fps / v.downsample << " tokens/s\n";
  if (!v.tokenizer_hash.empty()) std::cout << "tokenizer_hash: " << v.tokenizer_hash << "\n";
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
  if (IsGenerator(path)) return GeneratorInfo(path);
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

const anyrig::app::CommandRegistration kTrain{"train", "train the tokenizer or the generator",
                                              RunTrain};
const anyrig::app::CommandRegistration kModel{"model", "model sizes: parameters, GFLOP per window",
                                              RunModel};

}  // namespace
