// Adam with its moments by parameter name, so checkpoints hold them by name and a resumed run
// continues bit-for-bit. Both training loops (tokenizer, generator) use it.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "skeleton/status.h"
#include "tokenizer/model.h"

namespace anyrig::train {

class Adam {
 public:
  Adam(const torch::OrderedDict<std::string, torch::Tensor>& named_parameters, double beta1,
       double beta2);
  void ZeroGrad();
  // One update with bias correction for the `step`-th update (0-based).
  void Step(double lr, int64_t step);
  // "adam/m/<name>", "adam/v/<name>" (dots of the name kept; the file maps them to '/').
  void Save(tokenizer::TrainingState* state) const;
  Status Load(const tokenizer::TrainingState& state);
  const std::vector<torch::Tensor>& params() const { return params_; }
  // The moments, m then v, in parameter order (data-parallel ranks start from rank 0's).
  std::vector<torch::Tensor> moments() const;

 private:
  double b1_, b2_;
  std::vector<std::string> names_;
  std::vector<torch::Tensor> params_, m_, v_;
};

// Linear warm-up to `lr`, then exponential decay by `decay_per_1000` per 1000 steps, never
// under lr * min_ratio.
double WarmupDecayRate(double lr, int warmup_steps, double decay_per_1000, double min_ratio,
                       int64_t step);

}  // namespace anyrig::train
