// The fused attention kernel against LibTorch's softmax(q k^T * scale) v: sequence lengths
// that are and are not multiples of the vector width (1 to 100 joints, 64 frames), one to
// four heads, large scores (softmax stability), both thread counts, gradients against
// LibTorch's autograd, and the network's attention that uses it.
#include "tokenizer/attention_kernel.h"

#include <gtest/gtest.h>

#include "tokenizer/network.h"

namespace anyrig::tokenizer {
namespace {

// The reference: [N, L, 3, H, dh] -> [N, L, H * dh] with LibTorch ops.
torch::Tensor ReferenceAttention(const torch::Tensor& projected, double scale) {
  const int64_t N = projected.size(0), L = projected.size(1);
  const torch::Tensor qkv = projected.permute({2, 0, 3, 1, 4});  // [3, N, H, L, dh]
  const torch::Tensor scores = torch::matmul(qkv[0], qkv[1].transpose(-2, -1)) * scale;
  return torch::matmul(scores.softmax(-1), qkv[2]).transpose(1, 2).reshape({N, L, -1});
}

TEST(AttentionKernelTest, EqualsLibTorchAttentionOnShortAndLongSequences) {
  if (!FusedAttentionAvailable()) GTEST_SKIP() << "this CPU has no AVX2 + FMA";
  torch::manual_seed(3);
  struct Shape { int64_t n, length, heads, width; };
  const int threads = torch::get_num_threads();
  for (const Shape& s : {Shape{3, 1, 2, 8}, Shape{5, 7, 4, 16}, Shape{2, 24, 4, 16},
                         Shape{3, 64, 4, 16}, Shape{1, 33, 1, 24}, Shape{4, 100, 2, 8},
                         Shape{2, 9, 3, 32}}) {
    const torch::Tensor projected = torch::randn({s.n, s.length, 3, s.heads, s.width});
    ASSERT_TRUE(FusedAttentionFits(projected));
    const double scale = 1.0 / std::sqrt(static_cast<double>(s.width));
    const torch::Tensor expected = ReferenceAttention(projected, scale);
    for (int t : {1, 2}) {
      torch::set_num_threads(t);
      const torch::Tensor got = FusedSelfAttention(projected, scale);
      ASSERT_EQ(got.sizes(), expected.sizes());
      EXPECT_TRUE(torch::allclose(got, expected, 1e-5, 1e-5))
          << "N " << s.n << " L " << s.length << " H " << s.heads << " dh " << s.width << ", "
          << t << " threads: max difference " << (got - expected).abs().max().item<float>();
    }
  }
  torch::set_num_threads(threads);
}

TEST(AttentionKernelTest, LargeScoresStayFinite) {
  if (!FusedAttentionAvailable()) GTEST_SKIP() << "this CPU has no AVX2 + FMA";
  torch::manual_seed(4);
  // scores in the hundreds: a softmax without the max subtraction overflows to inf / NaN
  const torch::Tensor projected = torch::randn({2, 24, 3, 2, 16}) * 30;
  const torch::Tensor got = FusedSelfAttention(projected, 0.25);
  EXPECT_TRUE(torch::isfinite(got).all().item<bool>());
  EXPECT_TRUE(torch::allclose(got, ReferenceAttention(projected, 0.25), 1e-4, 1e-4));
}

TEST(AttentionKernelTest, GradientsEqualLibTorchAutograd) {
  if (!FusedAttentionAvailable()) GTEST_SKIP() << "this CPU has no AVX2 + FMA";
  torch::manual_seed(6);
  const int threads = torch::get_num_threads();
  for (const auto& shape : {std::vector<int64_t>{4, 24, 3, 4, 16}, std::vector<int64_t>{2, 13, 3, 2, 8},
                            std::vector<int64_t>{3, 64, 3, 4, 16}, std::vector<int64_t>{1, 1, 3, 1, 8}}) {
    const torch::Tensor base = torch::randn(shape);
    const torch::Tensor weights = torch::randn({shape[0], shape[1], shape[3] * shape[4]});
    const double scale = 0.25;
    const torch::Tensor reference_input = base.clone().requires_grad_(true);
    (ReferenceAttention(reference_input, scale) * weights).sum().backward();
    for (int t : {1, 2}) {
      torch::set_num_threads(t);
      const torch::Tensor input = base.clone().requires_grad_(true);
      const torch::Tensor out = FusedSelfAttention(input, scale);
      ASSERT_TRUE(out.requires_grad());
      (out * weights).sum().backward();
      EXPECT_TRUE(torch::allclose(input.grad(), reference_input.grad(), 1e-4, 1e-5))
          << "L " << shape[1] << ", " << t << " threads: max difference "
          << (input.grad() - reference_input.grad()).abs().max().item<float>();
    }
  }
  torch::set_num_threads(threads);
}

TEST(AttentionKernelTest, InputsItDoesNotFitAreRefused) {
  EXPECT_FALSE(FusedAttentionFits(torch::randn({2, 5, 3, 4, 4})));  // head width 4
  EXPECT_FALSE(FusedAttentionFits(torch::randn({2, 5, 3, 4, 8}, torch::kDouble)));
  EXPECT_FALSE(FusedAttentionFits(torch::randn({2, 5, 3, 4, 16}).transpose(0, 1)));
  EXPECT_FALSE(FusedAttentionFits(torch::randn({2, 0, 3, 4, 8})));
}

TEST(AttentionKernelTest, SelfAttentionWithoutAutogradEqualsTheAutogradPath) {
  torch::manual_seed(5);
  SelfAttention attention(64, 4);  // the shipped width: head width 16, the fused kernel
  const torch::Tensor x = torch::randn({6, 24, 64});
  const torch::Tensor with_grad = attention->forward(x);
  ASSERT_TRUE(with_grad.requires_grad());
  with_grad.sum().backward();
  for (const auto& parameter : attention->parameters()) {
    ASSERT_TRUE(parameter.grad().defined());
    EXPECT_GT(parameter.grad().abs().sum().item<float>(), 0.0f);
  }
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::allclose(attention->forward(x), with_grad.detach(), 1e-5, 1e-5));
}

}  // namespace
}  // namespace anyrig::tokenizer
