// `anyrig train|finetune tokenizer|generator` and `anyrig model info|export|average|upgrade`: the
// loops (one option set for all four) and model sizes.
#include <algorithm>
#include <climits>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <iostream>
#include <string>
#include <vector>

#include "app/cli_args.h"
#include "app/command.h"
#include "generator/model.h"
#include "pipeline/motion_codec.h"
#include "skeleton/escape.h"
#include "text/sentence_encoder.h"
#include "tokenizer/config.h"
#include "tokenizer/hdf5_io.h"
#include "tokenizer/model.h"
#include "tokenizer/network.h"
#include "train/corpus.h"
#include "train/fine_tune.h"
#include "train/generator_trainer.h"
#include "train/trainer.h"
#include "train/weight_average.h"

namespace {

using anyrig::app::OptionSpec;
using anyrig::app::ParsedArgs;

constexpr int kExitInput = 1, kExitUsage = 2;

bool ParseInt(const ParsedArgs& p, const std::string& name, long long lo, long long* out) {
  if (!p.Has(name) || anyrig::app::ParseInteger(p.Get(name), lo, LLONG_MAX, out)) return true;
  std::cerr << "anyrig: " << name << " needs an integer >= " << lo << ", got '" << p.Get(name) << "'\n";
  return false;
}

bool ParsePositive(const ParsedArgs& p, const std::string& who, const std::string& name,
                   double* out) {
  double v = 0;
  if (!p.Has(name)) return true;
  if (anyrig::app::ParseNumber(p.Get(name), &v) && v > 0) {
    *out = v;
    return true;
  }
  std::cerr << who << ": " << name << " needs a positive number, got '" << p.Get(name) << "'\n";
  return false;
}

// What each kind of run asks for besides the options every run shares.
enum class Model { kTokenizer, kGenerator };
enum class Run { kTrain, kFineTune };

std::vector<OptionSpec> RunOptionSpecs(Model model, Run run) {
  const bool gen = model == Model::kGenerator, tune = run == Run::kFineTune;
  std::vector<OptionSpec> specs;
  if (tune) {
    specs.push_back({"--data", "", "DIR|MANIFEST", "the new rig's clips: a folder of .bvh files "
                     "(captions.jsonl or CLIP.txt for captions) or a manifest.jsonl (required)"});
    specs.push_back({"--from", "", "MODEL", std::string("the model to tune (default ") +
                     (gen ? anyrig::generator::DefaultGeneratorPath()
                          : anyrig::pipeline::DefaultTokenizerPath()) + ")"});
    specs.push_back({"--config", "", "YAML", "training settings (default: the model's own)"});
    specs.push_back({"--freeze", "", "PARTS", std::string("comma-separated parts to keep as they are: ") +
                     (gen ? "masked_transformer, residual_transformer, rig_encoder, text_projection, length_estimator"
                          : "encoder, modulation, codebooks, decoder")});
    specs.push_back({"--lr", "", "X", "learning rate (default 1e-4)"});
    specs.push_back({"--warmup", "", "N", "warm-up steps (default 20)"});
    specs.push_back({"--holdout", "", "N", "hold out every N-th clip of each rig of a folder (default 5)"});
    specs.push_back({"--from-scratch", "", "", "fresh weights with the --from model's config and "
                     "statistics (the baseline without pre-training)"});
  } else {
    specs.push_back({"--config", "", "YAML", std::string("model and training config (required), e.g. configs/") +
                     (gen ? "generator" : "tokenizer") + "/small.yaml"});
    specs.push_back({"--init-from", "", "MODEL", "start from this model's weights"});
    specs.push_back({"--data", "", "DIR", gen ? "train on every captioned .bvh file in DIR (captions.jsonl "
                                                "or CLIP.txt) instead of a manifest"
                                              : "train on every .bvh file in DIR instead of a manifest"});
    specs.push_back({"--manifest", "", "FILE", "manifest.jsonl (default " + anyrig::train::DefaultManifest() + ")"});
  }
  if (gen) {
    specs.push_back({"--tokenizer", "", "MODEL", "the tokenizer whose tokens it learns (default " +
                     anyrig::pipeline::DefaultTokenizerPath() + ")"});
    specs.push_back({"--new-tokenizer", "", "", std::string("the ") + (tune ? "--from" : "--init-from") +
                     " generator learnt another tokenizer's tokens (an earlier version of "
                     "--tokenizer, same layers and codes): continue it on the new ones"});
  }
  const std::vector<OptionSpec> shared = {
      {"--out", "", "DIR", "output folder: checkpoint.h5, model.h5, train.log (required)"},
      {"--steps", "", "N", tune ? "total steps (default 300)" : "total steps (default: the config's train.steps)"},
      {"--batch", "", "B", gen ? "samples per step, all ranks together (default: the config's)"
                               : "windows per step, all ranks together (default: the config's)"},
      {"--seed", "", "S", "seed of the initial weights and of every random draw (default 0)"},
      {"--resume", "", "", "continue from DIR/checkpoint.h5 (bit-for-bit)"},
      {"--threads", "", "T", "LibTorch threads (default 2)"},
      {"--cache", "", "FILE", "feature cache (default DIR/corpus.h5)"},
      {"--profiles", "", "DIR", "rig profiles (default " + anyrig::pipeline::DefaultProfilesDir() + ")"},
      {"--max-minutes", "", "M", "stop with a checkpoint and model after M minutes"},
      {"--validation-split", "", "S", "manifest split to validate on (default test; 'none')"},
      {"--half", "", "", "write model.h5 with float16 weights"},
      {"--quiet", "", "", "no progress lines on stderr"},
      {"--world-size", "", "N", "data-parallel processes in all (default $WORLD_SIZE or 1)"},
      {"--rank", "", "R", "this process's rank, 0..N-1 (default $RANK or 0)"},
      {"--master", "", "HOST:PORT", "rank 0's address (default $MASTER_ADDR:$MASTER_PORT or 127.0.0.1:29500)"},
      {"--dist-timeout", "", "S", "seconds to wait for the other ranks (default 300)"},
  };
  specs.insert(specs.end(), shared.begin(), shared.end());
  return specs;
}

// Fills the options every run shares; false after printing what is wrong.
bool ParseRunOptions(const ParsedArgs& p, const std::string& who, Model model, Run run,
                     anyrig::train::RunOptions* o) {
  const bool tune = run == Run::kFineTune;
  if (!p.Has("--out") || (tune ? !p.Has("--data") : !p.Has("--config"))) {
    std::cerr << who << ": " << (tune ? "--data" : "--config") << " and --out are required\n";
    return false;
  }
  o->config = p.Get("--config");
  o->out_dir = p.Get("--out");
  long long steps = tune ? 300 : -1, batch = -1, seed = 0, threads = 2, warmup = 20, holdout = 5;
  if (!ParseInt(p, "--steps", 0, &steps) || !ParseInt(p, "--batch", 1, &batch) ||
      !ParseInt(p, "--seed", 0, &seed) || !ParseInt(p, "--threads", 1, &threads) ||
      !ParseInt(p, "--warmup", 0, &warmup) || !ParseInt(p, "--holdout", 0, &holdout) ||
      !ParsePositive(p, who, "--max-minutes", &o->max_minutes)) {
    return false;
  }
  o->steps = steps;
  o->batch = static_cast<int>(batch);
  o->seed = static_cast<uint64_t>(seed);
  o->threads = static_cast<int>(threads);
  o->resume = p.Has("--resume");
  o->half_model = p.Has("--half");
  o->quiet = p.Has("--quiet");
  o->new_tokenizer = p.Has("--new-tokenizer");
  o->corpus.cache = p.Get("--cache");
  o->corpus.profiles_dir = p.Get("--profiles");
  const std::string vs = p.Get("--validation-split", "test");
  o->validation_split = vs == "none" ? "" : vs;
  if (tune) {
    const std::string data = p.Get("--data");
    if (data.size() > 6 && data.substr(data.size() - 6) == ".jsonl") {
      o->corpus.manifest = data;
    } else {
      o->corpus.folder = data;
      o->validation_split = "";
      o->holdout_every = static_cast<int>(holdout);
    }
    o->init_from = p.Get("--from", model == Model::kGenerator
                                       ? anyrig::generator::DefaultGeneratorPath()
                                       : anyrig::pipeline::DefaultTokenizerPath());
    o->lr = 1e-4;
    if (!ParsePositive(p, who, "--lr", &o->lr)) return false;
    o->warmup_steps = static_cast<int>(warmup);
    o->reinitialize = p.Has("--from-scratch");
    std::stringstream parts(p.Get("--freeze"));
    for (std::string part; std::getline(parts, part, ',');) {
      if (!part.empty()) o->freeze.push_back(part);
    }
  } else {
    o->init_from = p.Get("--init-from");
    if (p.Has("--data")) {
      o->corpus.folder = p.Get("--data");
      o->validation_split = "";
    } else {
      o->corpus.manifest = p.Get("--manifest", anyrig::train::DefaultManifest());
    }
  }
  // Data parallelism: torchrun's variables, then the flags.
  auto dist = anyrig::train::DistributedFromEnvironment({});
  if (!dist.ok()) {
    std::cerr << who << ": " << dist.status().message() << "\n";
    return false;
  }
  long long world = dist->world_size, rank = dist->rank;
  if (!ParseInt(p, "--world-size", 1, &world) || !ParseInt(p, "--rank", 0, &rank) ||
      !ParsePositive(p, who, "--dist-timeout", &dist->timeout_seconds)) {
    return false;
  }
  dist->world_size = static_cast<int>(world);
  dist->rank = static_cast<int>(rank);
  if (p.Has("--master")) {
    const anyrig::Status s = anyrig::train::ParseMaster(p.Get("--master"), &*dist);
    if (!s.ok()) {
      std::cerr << who << ": " << s.message() << "\n";
      return false;
    }
  }
  if (dist->rank >= dist->world_size) {
    std::cerr << who << ": rank " << dist->rank << " is outside the world of " << dist->world_size
              << " (ranks 0.." << dist->world_size - 1 << ")\n";
    return false;
  }
  o->distributed = *dist;
  if (dist->rank > 0) o->quiet = true;  // rank 0 speaks for the group
  return true;
}

// out_dir/train.log (rank R > 0: train.rankR.log), appended, starting with the command line.
bool OpenLog(const anyrig::train::RunOptions& o, const std::vector<std::string>& args,
             const std::string& who, std::ofstream* log) {
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  if (ec) {
    std::cerr << who << ": cannot create " << o.out_dir << ": " << ec.message() << "\n";
    return false;
  }
  const int rank = o.distributed.rank;
  const std::string path =
      o.out_dir + (rank > 0 ? "/train.rank" + std::to_string(rank) + ".log" : "/train.log");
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

// `anyrig train|finetune tokenizer|generator ...`
int RunModelTraining(const std::vector<std::string>& args, Model model, Run run) {
  const std::string who = std::string("anyrig ") + (run == Run::kTrain ? "train " : "finetune ") +
                          (model == Model::kTokenizer ? "tokenizer" : "generator");
  const std::vector<OptionSpec> specs = RunOptionSpecs(model, run);
  auto parsed = anyrig::app::ParseArgs(args, 2, specs);
  if (!parsed.ok()) {
    std::cerr << who << ": " << parsed.status().message() << "\n";
    return kExitUsage;
  }
  if (parsed->help) {
    std::cout << "usage: " << who
              << (run == Run::kTrain ? " --config C --out DIR [options]\n" : " --data DIR --out DIR [options]\n")
              << "\noptions:\n";
    anyrig::app::PrintOptions(std::cout, specs);
    return 0;
  }
  if (!parsed->positional.empty()) {
    std::cerr << who << ": unexpected argument '" << parsed->positional[0] << "'\n";
    return kExitUsage;
  }
  anyrig::Status s;
  std::ofstream log;
  if (model == Model::kTokenizer) {
    anyrig::train::TrainTokenizerOptions o;
    if (!ParseRunOptions(*parsed, who, model, run, &o)) return kExitUsage;
    if (!OpenLog(o, args, who, &log)) return kExitInput;
    s = anyrig::train::TrainTokenizer(o, log);
  } else {
    anyrig::train::TrainGeneratorOptions o;
    if (!ParseRunOptions(*parsed, who, model, run, &o)) return kExitUsage;
    o.tokenizer = parsed->Get("--tokenizer");
    if (!OpenLog(o, args, who, &log)) return kExitInput;
    s = anyrig::train::TrainGenerator(o, log);
  }
  if (!s.ok()) {
    log << "error: " << s.message() << "\n";
    std::cerr << who << ": " << s.message() << "\n";
    return kExitInput;
  }
  return 0;
}

int RunTrainOrFineTune(const std::vector<std::string>& args, Run run) {
  const std::string verb = run == Run::kTrain ? "train" : "finetune";
  if (args.size() < 2 || args[1] == "--help" || args[1] == "-h") {
    if (run == Run::kTrain) {
      std::cout << "usage: anyrig train tokenizer --config C --out DIR [options]\n"
                   "       anyrig train generator --config C --out DIR [options]\n";
    } else {
      std::cout << "usage: anyrig finetune tokenizer --data DIR|MANIFEST --out DIR [options]\n"
                   "       anyrig finetune generator --data DIR|MANIFEST --out DIR [options]\n"
                   "  tunes the shipped (or --from) model on a new rig's clips, then compares it\n"
                   "  before and after on held-out clips\n";
    }
    std::cout << "(anyrig " << verb << " tokenizer --help lists the options)\n";
    return args.size() < 2 ? kExitUsage : 0;
  }
  if (args[1] == "tokenizer") return RunModelTraining(args, Model::kTokenizer, run);
  if (args[1] == "generator") return RunModelTraining(args, Model::kGenerator, run);
  std::cerr << "anyrig " << verb << ": unknown model '" << args[1] << "' (tokenizer or generator)\n";
  return kExitUsage;
}

int RunTrain(const std::vector<std::string>& args) { return RunTrainOrFineTune(args, Run::kTrain); }
int RunFineTune(const std::vector<std::string>& args) {
  return RunTrainOrFineTune(args, Run::kFineTune);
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
  // A run with train.weight_average ships the average, so its checkpoint exports that too.
  const double decay = (*model)->config().train.weight_average;
  anyrig::train::WeightAverage average((*model)->network->named_parameters(), decay);
  anyrig::Status s = average.Load(state);
  std::map<std::string, std::string> attributes = {{"trained_steps", std::to_string(state.step)}};
  if (average.enabled()) {
    std::ostringstream text;  // as the training loop writes it ("0.998")
    text << decay;
    attributes["weight_average"] = text.str();
  }
  if (s.ok()) {
    anyrig::train::WeightAverage::Swapped averaged = average.SwapIn();
    s = anyrig::tokenizer::SaveTokenizerModel(parsed->Get("-o"), **model, nullptr,
                                              parsed->Has("--half"), attributes);
  }
  if (!s.ok()) {
    std::cerr << "anyrig model export: " << s.message() << "\n";
    return kExitInput;
  }
  std::cerr << "wrote " << parsed->Get("-o") << " (step " << state.step
            << (average.enabled() ? ", weight average" : "") << ")\n";
  return 0;
}

// Whether a model file is a checkpoint, and its step: a checkpoint's training state has it,
// a model its trained_steps attribute (0 when it has none). One open of the file for both.
struct ModelFileStep {
  bool checkpoint = false;
  int64_t step = 0;
};
ModelFileStep ReadModelFileStep(const std::string& path) {
  ModelFileStep out;
  auto r = anyrig::tokenizer::Hdf5Reader::Open(path);
  if (!r.ok()) return out;
  auto kind = (*r)->ReadString("", "kind");
  out.checkpoint = kind.ok() && *kind == "checkpoint";
  if (!out.checkpoint) {
    auto steps = (*r)->ReadString("", "trained_steps");
    if (steps.ok()) out.step = std::atoll(steps->c_str());
  }
  return out;
}

bool IsGeneratorFile(const std::string& path) {
  auto r = anyrig::tokenizer::Hdf5Reader::Open(path);
  if (!r.ok()) return false;
  auto format = (*r)->ReadString("", "format");
  return format.ok() && *format == "anyrig-generator";
}

// The generator files' half of `anyrig model average`: the mean of every network parameter.
int AverageGenerators(const std::vector<std::string>& paths, const std::string& out, bool half) {
  std::vector<std::unique_ptr<anyrig::generator::GeneratorModel>> models;
  std::vector<const anyrig::generator::GeneratorModel*> views;
  std::string steps;
  int64_t last_step = 0;
  for (const std::string& path : paths) {
    anyrig::tokenizer::TrainingState state;
    int64_t step = 0;
    auto r = anyrig::tokenizer::Hdf5Reader::Open(path);
    const bool checkpoint = r.ok() && (*r)->ReadInt("", "step").ok();
    if (r.ok() && !checkpoint) {
      auto trained = (*r)->ReadString("", "trained_steps");
      if (trained.ok()) step = std::atoll(trained->c_str());
    }
    auto m = anyrig::generator::LoadGeneratorModel(path, checkpoint ? &state : nullptr);
    if (!m.ok()) {
      std::cerr << "anyrig model average: " << m.status().message() << "\n";
      return kExitInput;
    }
    if (checkpoint) step = state.step;
    models.push_back(std::move(m).value());
    views.push_back(models.back().get());
    steps += (steps.empty() ? "" : " ") + std::to_string(step);
    last_step = std::max(last_step, step);
  }
  for (size_t i = 0; i + 1 < models.size(); ++i) {
    const anyrig::Status same = anyrig::generator::CheckSameGeneratorNetwork(*models[i], *models.back());
    if (!same.ok()) {
      std::cerr << "anyrig model average: " << paths[i] << " does not mix with " << paths.back()
                << ": " << same.message() << "\n";
      return kExitInput;
    }
  }
  anyrig::Status s = anyrig::generator::AverageGeneratorParameters(views, *models.back());
  if (s.ok()) {
    s = anyrig::generator::SaveGeneratorModel(
        out, *models.back(), nullptr, half,
        {{"trained_steps", std::to_string(last_step)}, {"averaged_steps", steps}});
  }
  if (!s.ok()) {
    std::cerr << "anyrig model average: " << s.message() << "\n";
    return kExitInput;
  }
  std::cerr << "wrote " << out << " (mean of generator steps " << steps << ")\n";
  return 0;
}

// `anyrig model average A.h5 B.h5 ... -o MODEL.h5 [--half]`: the mean of the parameters of
// checkpoints (or models) of one run, with the codebooks of the last. Checkpoints a few minutes
// apart scatter by ~7 % in Bandai JP; their mean is a less noisy pick to ship.
int RunAverage(const std::vector<std::string>& args) {
  const std::vector<OptionSpec> specs = {{"-o", "-o", "MODEL.h5", "output model (required)"},
                                         {"--half", "", "", "store network weights as float16"}};
  auto parsed = anyrig::app::ParseArgs(args, 2, specs);
  if (!parsed.ok() || parsed->positional.size() < 2 || !parsed->Has("-o")) {
    std::cerr << "usage: anyrig model average A.h5 B.h5 ... -o MODEL.h5 [--half]\n"
                 "  (two or more checkpoints or models of one run, tokenizers (codebooks from\n"
                 "  the last) or generators)\n";
    return kExitUsage;
  }
  if (IsGeneratorFile(parsed->positional.front())) {
    return AverageGenerators(parsed->positional, parsed->Get("-o"), parsed->Has("--half"));
  }
  std::vector<std::unique_ptr<anyrig::tokenizer::TokenizerModel>> models;
  std::vector<const anyrig::tokenizer::TokenizerModel*> views;
  std::string steps;
  int64_t last_step = 0;
  for (const std::string& path : parsed->positional) {
    const ModelFileStep file = ReadModelFileStep(path);
    anyrig::tokenizer::TrainingState state;
    auto m = anyrig::tokenizer::LoadTokenizerModel(path, file.checkpoint ? &state : nullptr);
    if (!m.ok()) {
      std::cerr << "anyrig model average: " << m.status().message() << "\n";
      return kExitInput;
    }
    if (!file.checkpoint) state.step = file.step;
    models.push_back(std::move(m).value());
    views.push_back(models.back().get());
    steps += (steps.empty() ? "" : " ") + std::to_string(state.step);
    last_step = std::max(last_step, state.step);
  }
  for (size_t i = 0; i + 1 < models.size(); ++i) {
    const anyrig::Status same = anyrig::tokenizer::CheckSameNetwork(*models[i], *models.back());
    if (!same.ok()) {
      std::cerr << "anyrig model average: " << parsed->positional[i] << " does not mix with "
                << parsed->positional.back() << ": " << same.message() << "\n";
      return kExitInput;
    }
  }
  anyrig::Status s = anyrig::tokenizer::AverageParameters(views, *models.back());
  if (s.ok()) {
    s = anyrig::tokenizer::SaveTokenizerModel(
        parsed->Get("-o"), *models.back(), nullptr, parsed->Has("--half"),
        {{"trained_steps", std::to_string(last_step)}, {"averaged_steps", steps}});
  }
  if (!s.ok()) {
    std::cerr << "anyrig model average: " << s.message() << "\n";
    return kExitInput;
  }
  std::cerr << "wrote " << parsed->Get("-o") << " (mean of steps " << steps << ")\n";
  return 0;
}

// `anyrig model upgrade OLD.h5 -o NEW.h5`: a model, checkpoint or tokens file of an anyrig
// before the integrity header (0.2), rewritten with it.
int RunUpgrade(const std::vector<std::string>& args) {
  const std::vector<OptionSpec> specs = {{"-o", "-o", "NEW.h5", "output file (required)"}};
  auto parsed = anyrig::app::ParseArgs(args, 2, specs);
  if (!parsed.ok() || parsed->positional.size() != 1 || !parsed->Has("-o")) {
    std::cerr << "usage: anyrig model upgrade OLD.h5 -o NEW.h5\n";
    return kExitUsage;
  }
  const anyrig::Status s =
      anyrig::tokenizer::UpgradeLegacyFile(parsed->positional[0], parsed->Get("-o"));
  if (!s.ok()) {
    std::cerr << "anyrig model upgrade: " << s.message() << "\n";
    return kExitInput;
  }
  auto r = anyrig::tokenizer::Hdf5Reader::Open(parsed->Get("-o"));
  auto format = r.ok() ? (*r)->ReadString("", "format") : anyrig::Result<std::string>(r.status());
  std::cerr << "wrote " << parsed->Get("-o") << " ("
            << (format.ok() ? anyrig::EscapeForMessage(*format) : format.status().message()) << ")\n";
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
    const std::string part = anyrig::train::GeneratorPart(p.key());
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
  if (args.size() >= 2 && args[1] == "upgrade") return RunUpgrade(args);
  if (args.size() >= 2 && args[1] == "average") return RunAverage(args);
  if (args.size() < 3 || args[1] != "info") {
    std::cout << "usage: anyrig model info CONFIG.yaml|MODEL.h5 [--frames 64] [--joints 24]\n"
                 "  parameters, codebook size, forward GFLOP per window (and a model's hash)\n"
                 "       anyrig model export CHECKPOINT.h5 -o MODEL.h5 [--half]\n"
                 "  a model file without optimizer state\n"
                 "       anyrig model average A.h5 B.h5 ... -o MODEL.h5 [--half]\n"
                 "  the mean of the weights of checkpoints of one run (codebooks of the last)\n"
                 "       anyrig model upgrade OLD.h5 -o NEW.h5\n"
                 "  a model, checkpoint or tokens file of an anyrig before 0.2, with the integrity header\n";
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
const anyrig::app::CommandRegistration kFineTune{
    "finetune", "tune the tokenizer or the generator on a new rig", RunFineTune};
const anyrig::app::CommandRegistration kModel{"model", "model sizes: parameters, GFLOP per window",
                                              RunModel};

}  // namespace
