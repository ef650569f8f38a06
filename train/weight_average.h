// An exponential moving average of the network weights, the model a run writes when the config
// asks for one. Checkpoints 5 minutes apart scatter by ~7 % in Bandai JP and more in root drift;
// the means of a run's last 3-7 checkpoints scored better than its last one
// (results/weight_average.md), so the model a run ships is the average, while training goes on
// from the raw weights.
//
//   WeightAverage average(model->network->named_parameters(), cfg.train.weight_average);
//   ... adam.Step(lr, step); average.Update();
//   { WeightAverage::Swapped s = average.SwapIn(); save the model; }  // raw weights back after
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "skeleton/status.h"
#include "tokenizer/model.h"

namespace anyrig::train {

class WeightAverage {
 public:
  // `decay` in [0, 1): the weight of the old average per step; 0 turns the average off (every
  // call is then a no-op and SwapIn leaves the weights as they are).
  WeightAverage(const torch::OrderedDict<std::string, torch::Tensor>& named_parameters,
                double decay);
  bool enabled() const { return decay_ > 0; }

  // After each optimizer step: average = decay * average + (1 - decay) * weights.
  void Update();

  // "average/<name>" in a checkpoint; a checkpoint without them (a run that had no average)
  // starts the average at its weights.
  void Save(tokenizer::TrainingState* state) const;
  Status Load(const tokenizer::TrainingState& state);

  // The averaged weights in the network until the guard goes out of scope.
  class Swapped {
   public:
    explicit Swapped(WeightAverage* owner);
    ~Swapped();
    Swapped(const Swapped&) = delete;
    Swapped& operator=(const Swapped&) = delete;

   private:
    WeightAverage* owner_;
  };
  Swapped SwapIn() { return Swapped(enabled() ? this : nullptr); }

 private:
  void Swap();
  double decay_;
  std::vector<std::string> names_;
  std::vector<torch::Tensor> params_, average_;
};

}  // namespace anyrig::train
