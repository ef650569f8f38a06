// Text -> tokens (MoMask's inference): the masked transformer fills layer 0 by iterative
// parallel decoding (all positions masked at first; each step samples every masked position,
// keeps the most confident ones and re-masks the rest, fewer each step along the cosine
// schedule), then the residual transformer adds layers 1..Q-1 one after the other. Both use
// classifier-free guidance: logits = uncond + cfg * (cond - uncond).
#pragma once

#include <torch/torch.h>

#include <cstdint>

#include "generator/network.h"
#include "tokenizer/rig_tensors.h"

namespace anyrig::generator {

// Fraction of positions masked at schedule time r in [0, 1]: cos(pi / 2 * r) (1 at r = 0).
double CosineMaskRatio(double r);
// Positions of n that training masks at schedule time r: at least 1, at most n.
int MaskedCount(int n, double r);
// uncond + scale * (cond - uncond)
torch::Tensor Guide(const torch::Tensor& cond, const torch::Tensor& uncond, double scale);
// Logits outside the top ceil((1 - top_k) * K) of the last dimension set to -inf (top_k = 0: none).
torch::Tensor TopKFilter(const torch::Tensor& logits, double top_k);

struct SampleOptions {
  int steps = 10;
  double cfg = 4.0;
  double temperature = 1.0;
  double top_k = 0.9;
  uint64_t seed = 0;
};

// Tokens [length, Q] int32 for one text embedding [text_dim] on one rig.
torch::Tensor SampleTokens(GeneratorNetwork& network, const torch::Tensor& text,
                           const tokenizer::RigTensors& rig, int length,
                           const SampleOptions& options);

// The length estimator's distribution over 1..max_tokens for a text on a rig, sampled with
// `seed` (temperature 1), limited to [min_tokens, max_tokens].
int SampleLength(GeneratorNetwork& network, const torch::Tensor& text,
                 const tokenizer::RigTensors& rig, uint64_t seed, int min_tokens, int max_tokens);

}  // namespace anyrig::generator
