#include "generator/sampling.h"

#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>
#include <cmath>

namespace anyrig::generator {

double CosineMaskRatio(double r) { return std::cos(M_PI / 2 * std::clamp(r, 0.0, 1.0)); }

int MaskedCount(int n, double r) {
  return std::clamp(static_cast<int>(std::ceil(CosineMaskRatio(r) * n)), 1, std::max(1, n));
}

torch::Tensor Guide(const torch::Tensor& cond, const torch::Tensor& uncond, double scale) {
  return uncond + scale * (cond - uncond);
}

torch::Tensor TopKFilter(const torch::Tensor& logits, double top_k) {
  if (top_k <= 0) return logits;
  const int64_t K = logits.size(-1);
  const int64_t keep = std::max<int64_t>(1, static_cast<int64_t>(std::ceil((1 - top_k) * K - 1e-9)));
  const torch::Tensor kth = std::get<0>(logits.topk(keep, -1)).narrow(-1, keep - 1, 1);
  return logits.masked_fill(logits < kth, -std::numeric_limits<float>::infinity());
}

namespace {

// Guided logits [S, K] of the masked (q < 0) or the residual (layer q) transformer.
torch::Tensor GuidedLogits(GeneratorNetwork& net, const torch::Tensor& input, int q,
                           const torch::Tensor& text_tok2, const torch::Tensor& rig_tok2,
                           double cfg) {
  torch::Tensor logits;
  if (q < 0) {
    const torch::Tensor batch = input.unsqueeze(0).expand({2, -1}).contiguous();
    logits = net->MaskedLogits(batch, text_tok2, rig_tok2, torch::Tensor());
  } else {
    const torch::Tensor b3 = input.unsqueeze(0).expand({2, -1, -1}).contiguous();
    logits = net->ResidualLogits(b3, torch::full({2}, q, torch::kLong), text_tok2, rig_tok2,
                                 torch::Tensor());
  }
  return Guide(logits[0], logits[1], cfg);
}

// One categorical draw per row of `logits` [S, K] at `temperature` (Gumbel-max).
torch::Tensor Draw(const torch::Tensor& logits, double temperature, at::Generator& gen) {
  torch::Tensor u = torch::rand(logits.sizes(), gen).clamp(1e-9, 1 - 1e-9);
  torch::Tensor gumbel = -torch::log(-torch::log(u));
  return (logits / temperature + gumbel).argmax(-1);
}

}  // namespace

torch::Tensor SampleTokens(GeneratorNetwork& net, const torch::Tensor& text,
                           const tokenizer::RigTensors& rig, int length, const SampleOptions& o) {
  torch::NoGradGuard no_grad;
  net->eval();
  auto gen = at::make_generator<at::CPUGeneratorImpl>(o.seed);
  const int Q = net->layers();
  const torch::Tensor rig_tok = net->RigToken(rig).unsqueeze(0).expand({2, -1});
  const torch::Tensor text2 = text.view({1, -1}).expand({2, -1});
  const torch::Tensor text_tok =
      net->TextToken(text2, torch::tensor({false, true}));  // row 0 cond, row 1 null
  // Layer 0: iterative decoding.
  torch::Tensor ids = torch::full({length}, net->mask_id(), torch::kLong);
  torch::Tensor masked = torch::ones({length}, torch::kBool);
  for (int step = 0; step < o.steps; ++step) {
    const torch::Tensor logits =
        TopKFilter(GuidedLogits(net, ids, -1, text_tok, rig_tok, o.cfg), o.top_k);
    const torch::Tensor drawn = Draw(logits, o.temperature, gen);
    const torch::Tensor probs = torch::softmax(logits, -1).gather(1, drawn.unsqueeze(1)).squeeze(1);
    ids = torch::where(masked, drawn, ids);
    // confidence of this step's draws; kept positions are never re-masked
    const torch::Tensor confidence = torch::where(masked, probs, torch::full_like(probs, 2.0));
    const int remask = step + 1 == o.steps
                           ? 0
                           : static_cast<int>(std::floor(CosineMaskRatio((step + 1.0) / o.steps) * length));
    masked = torch::zeros({length}, torch::kBool);
    if (remask > 0) {
      const torch::Tensor lowest = std::get<1>(confidence.topk(remask, 0, /*largest=*/false));
      masked.index_fill_(0, lowest, true);
      ids.masked_fill_(masked, net->mask_id());
    }
  }
  // Layers 1..Q-1, one after the other.
  torch::Tensor tokens = torch::zeros({length, Q}, torch::kLong);
  tokens.select(1, 0).copy_(ids);
  for (int q = 1; q < Q; ++q) {
    const torch::Tensor logits =
        TopKFilter(GuidedLogits(net, tokens, q, text_tok, rig_tok, o.cfg), o.top_k);
    tokens.select(1, q).copy_(Draw(logits, o.temperature, gen));
  }
  return tokens.to(torch::kInt);
}

int SampleLength(GeneratorNetwork& net, const torch::Tensor& text, const tokenizer::RigTensors& rig,
                 uint64_t seed, int min_tokens, int max_tokens) {
  torch::NoGradGuard no_grad;
  net->eval();
  auto gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  const torch::Tensor text_tok = net->TextToken(text.view({1, -1}), torch::tensor({false}));
  const torch::Tensor rig_tok = net->RigToken(rig).unsqueeze(0);
  torch::Tensor logits = net->LengthLogits(text_tok, rig_tok).squeeze(0);  // [max]
  const int64_t n = logits.size(0);
  const torch::Tensor lengths = torch::arange(1, n + 1, torch::kLong);
  logits = logits.masked_fill((lengths < min_tokens) | (lengths > max_tokens),
                              -std::numeric_limits<float>::infinity());
  const torch::Tensor c = Draw(logits.unsqueeze(0), 1.0, gen);
  return static_cast<int>(c.item<int64_t>()) + 1;
}

}  // namespace anyrig::generator
