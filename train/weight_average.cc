#include "train/weight_average.h"

namespace anyrig::train {

WeightAverage::WeightAverage(const torch::OrderedDict<std::string, torch::Tensor>& named,
                             double decay)
    : decay_(decay) {
  if (!enabled()) return;
  torch::NoGradGuard no_grad;
  for (const auto& p : named) {
    names_.push_back(p.key());
    params_.push_back(p.value());
    average_.push_back(p.value().detach().clone());
  }
}

void WeightAverage::Update() {
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < params_.size(); ++i) average_[i].lerp_(params_[i], 1 - decay_);
}

void WeightAverage::Save(tokenizer::TrainingState* s) const {
  for (size_t i = 0; i < params_.size(); ++i) s->tensors["average/" + names_[i]] = average_[i];
}

Status WeightAverage::Load(const tokenizer::TrainingState& s) {
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < params_.size(); ++i) {
    std::string key = names_[i];
    for (char& c : key) {
      if (c == '.') c = '/';
    }
    auto it = s.tensors.find("average/" + key);
    if (it == s.tensors.end()) {
      average_[i].copy_(params_[i]);
    } else if (it->second.sizes() != average_[i].sizes()) {
      return Status::Error("checkpoint: weight average of '" + names_[i] + "' is mis-shaped");
    } else {
      average_[i].copy_(it->second);
    }
  }
  return Status::Ok();
}

void WeightAverage::Swap() {
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < params_.size(); ++i) {
    torch::Tensor raw = params_[i].detach().clone();
    params_[i].copy_(average_[i]);
    average_[i].copy_(raw);
  }
}

WeightAverage::Swapped::Swapped(WeightAverage* owner) : owner_(owner) {
  if (owner_) owner_->Swap();
}

WeightAverage::Swapped::~Swapped() {
  if (owner_) owner_->Swap();
}

}  // namespace anyrig::train
