#include "generator/model.h"

#include <set>

#include "skeleton/escape.h"
#include "tokenizer/hdf5_io.h"

namespace anyrig::generator {
namespace {

std::string H5Name(std::string name) {
  for (char& c : name) {
    if (c == '.') c = '/';
  }
  return name;
}

}  // namespace

GeneratorModel::GeneratorModel(const GeneratorConfig& config, const TokenVocabulary& vocabulary,
                               uint64_t seed)
    : config_(config), vocabulary_(vocabulary) {
  torch::manual_seed(seed);
  network = GeneratorNetwork(config.model, vocabulary.layers, vocabulary.codebook_size);
}

int64_t GeneratorModel::ParameterCount() const {
  int64_t n = 0;
  for (const auto& p : network->parameters()) n += p.numel();
  return n;
}

std::string DefaultGeneratorPath() {
  if (const char* env = std::getenv("ANYRIG_GENERATOR"); env != nullptr && *env != '\0') return env;
  return std::string(ANYRIG_SOURCE_DIR) + "/models/generator.h5";
}

Status CheckSameGeneratorNetwork(const GeneratorModel& a, const GeneratorModel& b) {
  GeneratorConfig ca = a.config(), cb = b.config();
  ca.train = cb.train = GeneratorTrainConfig{};
  ca.sample = cb.sample = GeneratorSampleConfig{};
  if (GeneratorConfigToYaml(ca) != GeneratorConfigToYaml(cb)) {
    return Status::Error("another network config (model section)");
  }
  const TokenVocabulary &va = a.vocabulary(), &vb = b.vocabulary();
  if (va.tokenizer_hash != vb.tokenizer_hash || va.layers != vb.layers ||
      va.codebook_size != vb.codebook_size) {
    return Status::Error("trained on the tokens of another tokenizer");
  }
  return Status::Ok();
}

Status AverageGeneratorParameters(const std::vector<const GeneratorModel*>& models,
                                  GeneratorModel& into) {
  if (models.empty()) return Status::Error("AverageGeneratorParameters: no models to average");
  for (size_t i = 0; i < models.size(); ++i) {
    Status same = CheckSameGeneratorNetwork(*models[i], into);
    if (!same.ok()) {
      return same.WithPrefix("model " + std::to_string(i + 1) + " of " + std::to_string(models.size()));
    }
  }
  torch::NoGradGuard no_grad;
  std::map<std::string, torch::Tensor> sums;
  for (const GeneratorModel* m : models) {
    for (const auto& p : m->network->named_parameters(true)) {
      const torch::Tensor v = p.value().detach().to(torch::kDouble);
      auto it = sums.find(p.key());
      if (it == sums.end()) sums.emplace(p.key(), v.clone());
      else it->second.add_(v);
    }
  }
  for (auto& p : into.network->named_parameters(true)) {
    p.value().copy_((sums.at(p.key()) / static_cast<double>(models.size())).to(p.value().dtype()));
  }
  return Status::Ok();
}

Status SaveGeneratorModel(const std::string& path, const GeneratorModel& model,
                          const tokenizer::TrainingState* state, bool half,
                          const std::map<std::string, std::string>& attributes) {
  auto writer = tokenizer::Hdf5Writer::Create(path);
  if (!writer.ok()) return writer.status();
  tokenizer::Hdf5Writer& w = **writer;
  const TokenVocabulary& v = model.vocabulary();
  Status s = w.WriteString("", "format", "anyrig-generator");
  if (s.ok()) s = w.WriteInt("", "format_version", kGeneratorFormatVersion);
  if (s.ok()) s = w.WriteString("", "config", GeneratorConfigToYaml(model.config()));
  if (s.ok()) s = w.WriteInt("", "token_layers", v.layers);
  if (s.ok()) s = w.WriteInt("", "codebook_size", v.codebook_size);
  if (s.ok()) s = w.WriteInt("", "downsample", v.downsample);
  if (s.ok()) s = w.WriteDouble("", "fps", v.fps);
  if (s.ok()) s = w.WriteString("", "tokenizer_hash", v.tokenizer_hash);
  for (const auto& [k, value] : attributes) {
    if (s.ok()) s = w.WriteString("", k, value);
  }
  for (const auto& p : model.network->named_parameters(true)) {
    const torch::Tensor t = p.value().detach();
    const bool as_half = half && !state && t.scalar_type() == torch::kFloat;
    if (s.ok()) s = w.WriteTensor("network/" + H5Name(p.key()), as_half ? t.to(torch::kHalf) : t);
  }
  if (state) {
    if (s.ok()) s = w.WriteInt("", "step", state->step);
    for (const auto& [name, t] : state->tensors) {
      if (s.ok()) s = w.WriteTensor("training/" + H5Name(name), t);
    }
    for (const auto& [name, text] : state->text) {
      if (s.ok()) s = w.WriteString("", "training_" + name, text);
    }
  }
  if (!s.ok()) return s.WithPrefix(path);
  return w.Commit();
}

Result<std::unique_ptr<GeneratorModel>> LoadGeneratorModel(const std::string& path,
                                                           tokenizer::TrainingState* state) {
  auto reader = tokenizer::Hdf5Reader::Open(path);
  if (!reader.ok()) return reader.status();
  const tokenizer::Hdf5Reader& r = **reader;
  auto format = r.ReadString("", "format");
  if (!format.ok() || *format != "anyrig-generator") {
    return Status::Error(path + ": not an anyrig generator model" +
                         (format.ok() ? " (format '" + EscapeForMessage(*format) + "')" : ""));
  }
  auto version = r.ReadInt("", "format_version");
  if (!version.ok()) return version.status();
  if (*version != kGeneratorFormatVersion) {
    return Status::Error(path + ": format_version " + std::to_string(*version) +
                         ", this build reads version " + std::to_string(kGeneratorFormatVersion));
  }
  auto yaml = r.ReadString("", "config");
  if (!yaml.ok()) return yaml.status();
  auto config = ParseGeneratorConfig(*yaml, path + ": config");
  if (!config.ok()) return config.status();
  TokenVocabulary v;
  auto layers = r.ReadInt("", "token_layers");
  auto codes = r.ReadInt("", "codebook_size");
  auto ds = r.ReadInt("", "downsample");
  auto fps = r.ReadDouble("", "fps");
  auto hash = r.ReadString("", "tokenizer_hash");
  for (const Status& s : {layers.status(), codes.status(), ds.status(), fps.status(), hash.status()}) {
    if (!s.ok()) return s;
  }
  if (*layers < 2 || *layers > 16 || *codes < 2 || *codes > 65536 || *ds < 1 || !(*fps > 0)) {
    return Status::Error(path + ": vocabulary out of range (token_layers, codebook_size, "
                         "downsample or fps)");
  }
  v.layers = static_cast<int>(*layers);
  v.codebook_size = static_cast<int>(*codes);
  v.downsample = static_cast<int>(*ds);
  v.fps = *fps;
  v.tokenizer_hash = *hash;
  auto model = std::make_unique<GeneratorModel>(*config, v, 0);
  torch::NoGradGuard no_grad;
  std::set<std::string> expected;
  for (auto& p : model->network->named_parameters(true)) {
    const std::string name = "network/" + H5Name(p.key());
    expected.insert(name);
    auto value = r.ReadTensor(name);
    if (!value.ok()) return value.status();
    if (value->sizes() != p.value().sizes()) {
      return Status::Error(path + ": tensor " + name + " has shape " +
                           c10::str(value->sizes()) + ", the config implies " +
                           c10::str(p.value().sizes()));
    }
    p.value().copy_(value->to(torch::kFloat));
  }
  for (const std::string& name : r.Datasets("network")) {
    if (!expected.count(name)) return Status::Error(path + ": unexpected tensor " + EscapeForMessage(name, 200));
  }
  if (state) {
    auto step = r.ReadInt("", "step");
    if (!step.ok()) return Status::Error(path + ": not a checkpoint (no step)");
    state->step = *step;
    for (const std::string& name : r.Datasets("training")) {
      auto value = r.ReadTensor(name);
      if (!value.ok()) return value.status();
      state->tensors[name.substr(std::string("training/").size())] = *value;
    }
  }
  model->network->eval();
  return model;
}

}  // namespace anyrig::generator
