// A tokenizer model: config + feature statistics + network, the normalisation that sits
// between skeleton/features.h and the network, and the model file (DESIGN.md section 7).
//
//   auto model = LoadTokenizerModel("models/tokenizer.h5");
//   torch::Tensor x = model->NormalizeInput(raw_features, rig);     // [B, T, J, 26]
//   auto z = model->network->Encode(x, rig);
#pragma once

#include <torch/torch.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "skeleton/feature_stats.h"
#include "skeleton/status.h"
#include "tokenizer/config.h"
#include "tokenizer/network.h"
#include "tokenizer/rig_tensors.h"

namespace anyrig::tokenizer {

// Version of the model / checkpoint file layout this build reads and writes.
constexpr int kModelFormatVersion = 1;

class TokenizerModel {
 public:
  TokenizerModel(const TokenizerConfig& config, const FeatureStats& stats, uint64_t seed);

  const TokenizerConfig& config() const { return config_; }
  const FeatureStats& stats() const { return stats_; }
  SataNetwork network{nullptr};

  // Raw F_m [B, T, J, 26] -> normalised input (r only at the root, t only where carried).
  torch::Tensor NormalizeInput(const torch::Tensor& raw, const RigTensors& rig) const;
  // Normalised F_m -> the normalised 14-D target [B, T, J, 14] (q, t, r, c).
  static torch::Tensor TargetFromInput(const torch::Tensor& normalized_input);
  // Normalised 14-D output -> raw output features (r only at the root, t only where carried).
  torch::Tensor DenormalizeOutput(const torch::Tensor& output, const RigTensors& rig) const;

  // Digest of every tensor and the config: identifies the model in token files.
  std::string Hash() const;
  int64_t ParameterCount() const;

 private:
  TokenizerConfig config_;
  FeatureStats stats_;
  torch::Tensor mean_, std_;          // [26]
  torch::Tensor out_mean_, out_std_;  // [14]
};

// Everything a checkpoint adds to a model file: optimizer moments by parameter name, the
// step, and free-form training state (data sampler position, log).
struct TrainingState {
  int64_t step = 0;
  std::map<std::string, torch::Tensor> tensors;  // "adam/m/<param>", "adam/v/<param>"
  std::map<std::string, std::string> text;       // e.g. "log"
};

// Writes model (and, when `state` is given, a checkpoint) atomically. `half` stores the
// network's float tensors as float16 (models only; checkpoints stay float32).
Status SaveTokenizerModel(const std::string& path, const TokenizerModel& model,
                          const TrainingState* state = nullptr, bool half = false,
                          const std::map<std::string, std::string>& attributes = {});
// Strict load: format version, config, stats, every tensor the config implies with its
// exact shape; a missing, extra or mis-shaped tensor is an error naming it.
Result<std::unique_ptr<TokenizerModel>> LoadTokenizerModel(const std::string& path,
                                                           TrainingState* state = nullptr);

// Whether two models have the same network and normalisation, so their weights can be mixed:
// the config up to its train section, and the feature statistics. The error says which differs.
Status CheckSameNetwork(const TokenizerModel& a, const TokenizerModel& b);

// Stochastic weight averaging over checkpoints of a run: sets `into`'s network parameters
// to the mean of `models`' (each passing CheckSameNetwork with `into`, else an error naming
// the model by its place). Buffers, i.e. the codebooks and their EMA state, stay `into`'s: a code
// reset between two checkpoints would make the mean of that code meaningless, so pass the
// latest model as `into`.
Status AverageParameters(const std::vector<const TokenizerModel*>& models, TokenizerModel& into);

}  // namespace anyrig::tokenizer
