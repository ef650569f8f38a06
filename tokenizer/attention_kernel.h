// Multi-head self-attention over many short sequences (a rig's joints, a window's frames) in one
// fused pass on the CPU: scores, softmax and the weighted sum of the values of each (sequence,
// head) stay in registers and L1. LibTorch's CPU bmm instead makes one small GEMM call per
// matrix, which was 44 % of tokenization (results/tokenizer_bench.md). The kernel uses AVX2 and
// FMA, chosen at run time, so the build needs no -march flag and other CPUs keep the bmm path.
#pragma once

#include <torch/torch.h>

namespace anyrig::tokenizer {

// True when the CPU has AVX2 and FMA, unless the environment sets ANYRIG_FUSED_ATTENTION=0
// (for A/B benchmarks; read once).
bool FusedAttentionAvailable();

// Whether FusedSelfAttention takes this projection: float32, contiguous, head width a
// multiple of 8.
bool FusedAttentionFits(const torch::Tensor& projected);

// projected: [N, L, 3, H, dh], the q, k and v of every head (the in-projection's output).
// Returns softmax(q k^T * scale) v of every head as [N, L, H * dh], heads side by side, the
// layout the out-projection reads. Differentiable: with autograd on, the softmax is kept for
// a fused backward pass. Requires FusedAttentionAvailable() and FusedAttentionFits(projected).
torch::Tensor FusedSelfAttention(const torch::Tensor& projected, double scale);

}  // namespace anyrig::tokenizer
