#include "tokenizer/model.h"

#include <set>

#include "skeleton/escape.h"
#include "skeleton/features.h"
#include "tokenizer/hdf5_io.h"

namespace anyrig::tokenizer {
namespace {

constexpr int kOutputChannels[kOutputFeatureDim] = {0, 1, 2, 3, 4, 5, 23, 24, 25, 18, 19, 20, 21, 22};

// Buffers and parameters by their dotted module path, "/" separated for HDF5.
std::map<std::string, torch::Tensor> NamedTensors(const SataNetwork& network) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& p : network->named_parameters()) out["network/" + p.key()] = p.value();
  for (const auto& b : network->named_buffers()) {
    if (b.key() == "positions") continue;  // derived from the config
    out["network/" + b.key()] = b.value();
  }
  return out;
}

std::string H5Name(std::string name) {
  for (char& c : name) {
    if (c == '.') c = '/';
  }
  return name;
}

}  // namespace

TokenizerModel::TokenizerModel(const TokenizerConfig& config, const FeatureStats& stats,
                               uint64_t seed)
    : config_(config), stats_(stats) {
  torch::manual_seed(seed);
  network = SataNetwork(config);
  std::vector<float> mean(kDynamicFeatureDim), stdv(kDynamicFeatureDim);
  for (int c = 0; c < kDynamicFeatureDim; ++c) {
    mean[c] = static_cast<float>(stats.dynamic_mean.at(c));
    stdv[c] = static_cast<float>(stats.dynamic_std.at(c));
  }
  mean_ = torch::tensor(mean);
  std_ = torch::tensor(stdv);
  std::vector<int64_t> idx(kOutputChannels, kOutputChannels + kOutputFeatureDim);
  const torch::Tensor index = torch::tensor(idx, torch::kLong);
  out_mean_ = mean_.index_select(0, index);
  out_std_ = std_.index_select(0, index);
}

torch::Tensor TokenizerModel::NormalizeInput(const torch::Tensor& raw, const RigTensors& rig) const {
  torch::Tensor x = (raw - mean_) / std_;
  // r only at the root, t only where carried: "absent" stays exactly 0
  const torch::Tensor keep_r = rig.root_mask.view({1, 1, -1, 1});
  const torch::Tensor keep_t = rig.animated.view({1, 1, -1, 1});
  return torch::cat({x.narrow(-1, 0, kFeatureR), x.narrow(-1, kFeatureR, 4) * keep_r,
                     x.narrow(-1, kFeatureC, 1), x.narrow(-1, kFeatureT, 3) * keep_t},
                    -1);
}

torch::Tensor TokenizerModel::TargetFromInput(const torch::Tensor& x) {
  return torch::cat({x.narrow(-1, kFeatureQ, 6), x.narrow(-1, kFeatureT, 3),
                     x.narrow(-1, kFeatureR, 4), x.narrow(-1, kFeatureC, 1)},
                    -1);
}

torch::Tensor TokenizerModel::DenormalizeOutput(const torch::Tensor& out, const RigTensors& rig) const {
  const torch::Tensor y = out * out_std_ + out_mean_;
  const torch::Tensor keep_r = rig.root_mask.view({1, 1, -1, 1});
  const torch::Tensor keep_t = rig.animated.view({1, 1, -1, 1});
  return torch::cat({y.narrow(-1, kOutputQ, 6), y.narrow(-1, kOutputT, 3) * keep_t,
                     y.narrow(-1, kOutputR, 4) * keep_r, y.narrow(-1, kOutputC, 1)},
                    -1);
}

std::string TokenizerModel::Hash() const {
  std::string bytes = TokenizerConfigToYaml(config_);
  for (const auto& [name, t] : NamedTensors(network)) {
    const torch::Tensor c = t.detach().to(torch::kFloat).contiguous();
    bytes += name;
    bytes.append(static_cast<const char*>(c.data_ptr()), c.numel() * sizeof(float));
  }
  return HexDigest(bytes.data(), bytes.size());
}

int64_t TokenizerModel::ParameterCount() const {
  int64_t n = 0;
  for (const auto& p : network->parameters()) n += p.numel();
  return n;
}

Status CheckSameNetwork(const TokenizerModel& a, const TokenizerModel& b) {
  // The train section (learning rate, variants, ...) may differ, e.g. across continuations.
  TokenizerConfig ca = a.config(), cb = b.config();
  ca.train = cb.train = TrainConfig{};
  if (TokenizerConfigToYaml(ca) != TokenizerConfigToYaml(cb)) {
    return Status::Error("another network config (model, bottleneck, data or loss section)");
  }
  if (FeatureStatsToYaml(a.stats()) != FeatureStatsToYaml(b.stats())) {
    return Status::Error("other feature statistics (trained on other data)");
  }
  return Status::Ok();
}

Status AverageParameters(const std::vector<const TokenizerModel*>& models, TokenizerModel& into) {
  if (models.empty()) return Status::Error("AverageParameters: no models to average");
  for (size_t i = 0; i < models.size(); ++i) {
    Status same = CheckSameNetwork(*models[i], into);
    if (!same.ok()) {
      return same.WithPrefix("model " + std::to_string(i + 1) + " of " +
                             std::to_string(models.size()));
    }
  }
  torch::NoGradGuard no_grad;
  std::map<std::string, torch::Tensor> sums;
  for (const TokenizerModel* m : models) {
    for (const auto& p : m->network->named_parameters()) {
      const torch::Tensor v = p.value().detach().to(torch::kDouble);
      auto it = sums.find(p.key());
      if (it == sums.end()) sums.emplace(p.key(), v.clone());
      else it->second.add_(v);
    }
  }
  for (auto& p : into.network->named_parameters()) {
    p.value().copy_((sums.at(p.key()) / static_cast<double>(models.size())).to(p.value().dtype()));
  }
  return Status::Ok();
}

Status SaveTokenizerModel(const std::string& path, const TokenizerModel& model,
                          const TrainingState* state, bool half,
                          const std::map<std::string, std::string>& attributes) {
  auto writer = Hdf5Writer::Create(path);
  if (!writer.ok()) return writer.status();
  Hdf5Writer& w = **writer;
  Status s = w.WriteString("", "format", "anyrig-tokenizer");
  if (s.ok()) s = w.WriteInt("", "format_version", kModelFormatVersion);
  if (s.ok()) s = w.WriteString("", "config", TokenizerConfigToYaml(model.config()));
  if (s.ok()) s = w.WriteString("", "feature_stats", FeatureStatsToYaml(model.stats()));
  if (s.ok()) s = w.WriteString("", "kind", state ? "checkpoint" : "model");
  for (const auto& [k, v] : attributes) {
    if (s.ok()) s = w.WriteString("", k, v);
  }
  for (const auto& [name, t] : NamedTensors(model.network)) {
    const bool as_half = half && !state && t.scalar_type() == torch::kFloat &&
                         name.find("quantizer") == std::string::npos;
    if (s.ok()) s = w.WriteTensor(H5Name(name), as_half ? t.to(torch::kHalf) : t);
  }
  if (state) {
    if (s.ok()) s = w.WriteInt("", "step", state->step);
    for (const auto& [name, t] : state->tensors) {
      if (s.ok()) s = w.WriteTensor("training/" + H5Name(name), t);
    }
    for (const auto& [k, v] : state->text) {
      if (s.ok()) s = w.WriteString("training", k, v);
    }
  }
  if (!s.ok()) return s;
  return w.Commit();
}

Result<std::unique_ptr<TokenizerModel>> LoadTokenizerModel(const std::string& path,
                                                           TrainingState* state) {
  auto reader = Hdf5Reader::Open(path);
  if (!reader.ok()) return reader.status();
  const Hdf5Reader& r = **reader;
  auto format = r.ReadString("", "format");
  if (!format.ok() || *format != "anyrig-tokenizer") {
    return Status::Error(path + ": not an anyrig tokenizer model" +
                         (format.ok() ? " (format '" + EscapeForMessage(*format) + "')" : ""));
  }
  auto version = r.ReadInt("", "format_version");
  if (!version.ok()) return version.status();
  if (*version != kModelFormatVersion) {
    return Status::Error(path + ": format_version " + std::to_string(*version) +
                         ", this build reads " + std::to_string(kModelFormatVersion));
  }
  auto config_text = r.ReadString("", "config");
  if (!config_text.ok()) return config_text.status();
  auto config = ParseTokenizerConfig(*config_text, path + " (config)");
  if (!config.ok()) return config.status();
  auto stats_text = r.ReadString("", "feature_stats");
  if (!stats_text.ok()) return stats_text.status();
  auto stats = FeatureStatsFromYaml(*stats_text, path + " (feature_stats)");
  if (!stats.ok()) return stats.status();
  auto model = std::make_unique<TokenizerModel>(*config, *stats, 0);
  std::set<std::string> present;
  for (const std::string& n : r.Datasets("network")) present.insert(n);
  torch::NoGradGuard no_grad;
  for (auto& [name, t] : NamedTensors(model->network)) {
    const std::string h5 = H5Name(name);
    if (!present.count(h5)) return Status::Error(path + ": tensor '" + h5 + "' missing");
    auto value = r.ReadTensor(h5);
    if (!value.ok()) return value.status();
    if (value->sizes() != t.sizes()) {
      std::ostringstream msg;
      msg << path << ": tensor '" << h5 << "' has shape " << value->sizes() << ", expected "
          << t.sizes();
      return Status::Error(msg.str());
    }
    t.copy_(value->to(t.scalar_type()));
    present.erase(h5);
  }
  if (!present.empty()) return Status::Error(path + ": unexpected tensor '" + EscapeForMessage(*present.begin(), 200) + "'");
  if (state) {
    auto kind = r.ReadString("", "kind");
    if (!kind.ok() || *kind != "checkpoint") {
      return Status::Error(path + ": a model, not a checkpoint (no training state)");
    }
    auto step = r.ReadInt("", "step");
    if (!step.ok()) return step.status();
    state->step = *step;
    for (const std::string& n : r.Datasets("training")) {
      auto value = r.ReadTensor(n);
      if (!value.ok()) return value.status();
      std::string key = n.substr(std::string("training/").size());
      state->tensors[key] = *value;
    }
  }
  return model;
}

}  // namespace anyrig::tokenizer
