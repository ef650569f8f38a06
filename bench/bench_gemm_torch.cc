// Float GEMM rate LibTorch really gets on this machine (DESIGN.md section 9: with the reference
// BLAS it is ~6 GFLOP/s, with libopenblas0-openmp ~185-200 on 2 cores).
#include <chrono>
#include <cstdio>

#include <ATen/Parallel.h>
#include <torch/torch.h>

namespace {
double GflopsFor(int n, int threads, int repeats) {
  at::set_num_threads(threads);
  torch::manual_seed(0);
  const torch::Tensor a = torch::randn({n, n});
  const torch::Tensor b = torch::randn({n, n});
  torch::Tensor c = torch::matmul(a, b);  // warm-up
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < repeats; ++i) c = torch::matmul(a, b);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return 2.0 * n * n * static_cast<double>(n) * repeats / seconds / 1e9;
}
// Largest error of a float32 product against the same product in float64, relative to the
// largest entry: the check that a BLAS setting (OPENBLAS_CORETYPE...) still computes right.
double RelativeError(int n, int threads) {
  at::set_num_threads(threads);
  torch::manual_seed(1);
  const torch::Tensor a = torch::randn({n, n}), b = torch::randn({n, n});
  const torch::Tensor c = torch::matmul(a, b).to(torch::kDouble);
  const torch::Tensor ref = torch::matmul(a.to(torch::kDouble), b.to(torch::kDouble));
  return ((c - ref).abs().max() / ref.abs().max()).item<double>();
}
}  // namespace

int main() {
  std::printf("| matmul (float32) | threads | GFLOP/s |\n|---|---|---|\n");
  for (int threads : {1, 2}) {
    for (int n : {256, 1024}) {
      const int repeats = n == 1024 ? 20 : 400;
      std::printf("| %dx%d | %d | %.1f |\n", n, n, threads, GflopsFor(n, threads, repeats));
    }
  }
  std::printf("\nfloat32 vs float64 product, 1024x1024: max error %.2e of the largest entry "
              "(1 thread), %.2e (2 threads)\n",
              RelativeError(1024, 1), RelativeError(1024, 2));
  std::printf("\n%s\n", at::get_parallel_info().c_str());
  return 0;
}
