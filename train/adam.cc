#include "train/adam.h"

#include <algorithm>
#include <cmath>

namespace anyrig::train {

Adam::Adam(const torch::OrderedDict<std::string, torch::Tensor>& named, double beta1, double beta2)
    : b1_(beta1), b2_(beta2) {
  for (const auto& p : named) {
    names_.push_back(p.key());
    params_.push_back(p.value());
    m_.push_back(torch::zeros_like(p.value()));
    v_.push_back(torch::zeros_like(p.value()));
  }
}

void Adam::ZeroGrad() {
  for (auto& p : params_) {
    if (p.grad().defined()) p.mutable_grad().zero_();
  }
}

void Adam::Step(double lr, int64_t step) {
  torch::NoGradGuard no_grad;
  const double bc1 = 1 - std::pow(b1_, step + 1), bc2 = 1 - std::pow(b2_, step + 1);
  for (size_t i = 0; i < params_.size(); ++i) {
    const torch::Tensor& g = params_[i].grad();
    if (!g.defined()) continue;
    m_[i].mul_(b1_).add_(g, 1 - b1_);
    v_[i].mul_(b2_).addcmul_(g, g, 1 - b2_);
    const torch::Tensor denom = (v_[i] / bc2).sqrt_().add_(1e-8);
    params_[i].addcdiv_(m_[i], denom, -lr / bc1);
  }
}

void Adam::Save(tokenizer::TrainingState* s) const {
  for (size_t i = 0; i < params_.size(); ++i) {
    s->tensors["adam/m/" + names_[i]] = m_[i];
    s->tensors["adam/v/" + names_[i]] = v_[i];
  }
}

Status Adam::Load(const tokenizer::TrainingState& s) {
  for (size_t i = 0; i < params_.size(); ++i) {
    std::string key = names_[i];
    for (char& c : key) {
      if (c == '.') c = '/';
    }
    auto m = s.tensors.find("adam/m/" + key), v = s.tensors.find("adam/v/" + key);
    if (m == s.tensors.end() || v == s.tensors.end() || m->second.sizes() != m_[i].sizes()) {
      return Status::Error("checkpoint: Adam state of '" + names_[i] + "' missing or mis-shaped");
    }
    m_[i].copy_(m->second);
    v_[i].copy_(v->second);
  }
  return Status::Ok();
}

std::vector<torch::Tensor> Adam::moments() const {
  std::vector<torch::Tensor> out = m_;
  out.insert(out.end(), v_.begin(), v_.end());
  return out;
}

double WarmupDecayRate(double lr, int warmup_steps, double decay_per_1000, double min_ratio,
                       int64_t step) {
  if (step < warmup_steps) return lr * (step + 1) / warmup_steps;
  const double decayed = lr * std::pow(decay_per_1000, (step - warmup_steps) / 1000.0);
  return std::max(decayed, lr * min_ratio);
}

}  // namespace anyrig::train
