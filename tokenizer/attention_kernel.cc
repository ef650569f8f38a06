#include "tokenizer/attention_kernel.h"

#include <ATen/Parallel.h>
#include <ATen/record_function.h>
#include <immintrin.h>

#include <algorithm>
#include <utility>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <vector>

namespace anyrig::tokenizer {

namespace {

// Functions compiled for AVX2 + FMA only; they are called only after FusedAttentionAvailable().
#define ANYRIG_AVX2 __attribute__((target("avx2,fma")))

// e^x, Cephes' single-precision polynomial (relative error about 2e-7). x is clamped below at
// -87.3 so that 2^n stays a normal float; softmax feeds it x <= 0 only.
ANYRIG_AVX2 inline __m256 Exp(__m256 x) {
  x = _mm256_max_ps(x, _mm256_set1_ps(-87.3f));
  const __m256 n = _mm256_floor_ps(
      _mm256_fmadd_ps(x, _mm256_set1_ps(1.44269504088896341f), _mm256_set1_ps(0.5f)));
  x = _mm256_fnmadd_ps(n, _mm256_set1_ps(0.693359375f), x);  // x - n ln 2, ln 2 in two parts
  x = _mm256_fnmadd_ps(n, _mm256_set1_ps(-2.12194440e-4f), x);
  __m256 y = _mm256_set1_ps(1.9875691500e-4f);
  y = _mm256_fmadd_ps(y, x, _mm256_set1_ps(1.3981999507e-3f));
  y = _mm256_fmadd_ps(y, x, _mm256_set1_ps(8.3334519073e-3f));
  y = _mm256_fmadd_ps(y, x, _mm256_set1_ps(4.1665795894e-2f));
  y = _mm256_fmadd_ps(y, x, _mm256_set1_ps(1.6666665459e-1f));
  y = _mm256_fmadd_ps(y, x, _mm256_set1_ps(5.0000001201e-1f));
  y = _mm256_fmadd_ps(y, _mm256_mul_ps(x, x), _mm256_add_ps(x, _mm256_set1_ps(1.0f)));
  const __m256i two_n = _mm256_slli_epi32(
      _mm256_add_epi32(_mm256_cvttps_epi32(n), _mm256_set1_epi32(127)), 23);
  return _mm256_mul_ps(y, _mm256_castsi256_ps(two_n));
}

ANYRIG_AVX2 inline float HorizontalMax(__m256 v) {
  __m128 a = _mm_max_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  a = _mm_max_ps(a, _mm_movehl_ps(a, a));
  a = _mm_max_ss(a, _mm_shuffle_ps(a, a, 1));
  return _mm_cvtss_f32(a);
}

ANYRIG_AVX2 inline float HorizontalSum(__m256 v) {
  __m128 a = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  a = _mm_add_ps(a, _mm_movehl_ps(a, a));
  a = _mm_add_ss(a, _mm_shuffle_ps(a, a, 1));
  return _mm_cvtss_f32(a);
}

// For R rows of q (q_stride apart): s[r][0, 8 * B) = scale * (q[r] . column j of kt), for B
// blocks of 8 columns. R x B independent accumulators over the head width share each load of
// kt.
template <int R, int B>
ANYRIG_AVX2 inline void ScoreBlocks(const float* q, int64_t q_stride, const float* kt,
                                    int64_t kt_stride, int64_t width, __m256 scale, float* s,
                                    int64_t s_stride) {
  __m256 acc[R][B];
  for (int r = 0; r < R; ++r) {
    for (int b = 0; b < B; ++b) acc[r][b] = _mm256_setzero_ps();
  }
  for (int64_t c = 0; c < width; ++c) {
    __m256 qc[R];
    for (int r = 0; r < R; ++r) qc[r] = _mm256_broadcast_ss(q + r * q_stride + c);
    const float* row = kt + c * kt_stride;
    for (int b = 0; b < B; ++b) {
      const __m256 column = _mm256_loadu_ps(row + 8 * b);
      for (int r = 0; r < R; ++r) acc[r][b] = _mm256_fmadd_ps(qc[r], column, acc[r][b]);
    }
  }
  for (int r = 0; r < R; ++r) {
    for (int b = 0; b < B; ++b) {
      _mm256_storeu_ps(s + r * s_stride + 8 * b, _mm256_mul_ps(acc[r][b], scale));
    }
  }
}

// ScoreBlocks over all `blocks` column blocks, four at a time.
template <int R>
ANYRIG_AVX2 inline void ScoreRows(const float* q, int64_t q_stride, const float* kt,
                                  int64_t kt_stride, int64_t blocks, int64_t width,
                                  __m256 scale, float* s, int64_t s_stride) {
  for (int64_t b = 0; b < blocks; b += 4) {
    const float* k = kt + 8 * b;
    float* out = s + 8 * b;
    switch (std::min<int64_t>(4, blocks - b)) {
      case 4: ScoreBlocks<R, 4>(q, q_stride, k, kt_stride, width, scale, out, s_stride); break;
      case 3: ScoreBlocks<R, 3>(q, q_stride, k, kt_stride, width, scale, out, s_stride); break;
      case 2: ScoreBlocks<R, 2>(q, q_stride, k, kt_stride, width, scale, out, s_stride); break;
      default: ScoreBlocks<R, 1>(q, q_stride, k, kt_stride, width, scale, out, s_stride); break;
    }
  }
}

// Scores s[0, 8 * blocks) -> exp(s - max) over the valid columns (last_valid masks the lanes
// of the last block), 0 in the padding. Returns 1 / their sum in every lane.
ANYRIG_AVX2 inline __m256 SoftmaxNumerators(float* s, int64_t blocks, __m256 last_valid) {
  const __m256 minus_inf = _mm256_set1_ps(-std::numeric_limits<float>::infinity());
  float* last = s + 8 * (blocks - 1);
  _mm256_storeu_ps(last, _mm256_blendv_ps(minus_inf, _mm256_loadu_ps(last), last_valid));
  __m256 vmax = minus_inf;
  for (int64_t b = 0; b < blocks; ++b) vmax = _mm256_max_ps(vmax, _mm256_loadu_ps(s + 8 * b));
  const __m256 row_max = _mm256_set1_ps(HorizontalMax(vmax));
  __m256 vsum = _mm256_setzero_ps();
  for (int64_t b = 0; b < blocks; ++b) {
    __m256 e = Exp(_mm256_sub_ps(_mm256_loadu_ps(s + 8 * b), row_max));
    if (b == blocks - 1) e = _mm256_and_ps(e, last_valid);
    _mm256_storeu_ps(s + 8 * b, e);
    vsum = _mm256_add_ps(vsum, e);
  }
  return _mm256_set1_ps(1.0f / HorizontalSum(vsum));
}

// For R rows of weights p (p_stride apart): out[r][0, 8 W) = scale[r] * sum_j p[r][j] v[j],
// with even and odd j in separate accumulators (2 R W independent chains).
template <int R, int W>
ANYRIG_AVX2 inline void WeightedSum(const float* p, int64_t p_stride, const float* v,
                                    int64_t stride, int64_t L, const __m256* scale, float* out,
                                    int64_t out_stride) {
  __m256 even[R][W], odd[R][W];
  for (int r = 0; r < R; ++r) {
    for (int w = 0; w < W; ++w) even[r][w] = odd[r][w] = _mm256_setzero_ps();
  }
  int64_t j = 0;
  for (; j + 1 < L; j += 2) {
    for (int w = 0; w < W; ++w) {
      const __m256 v0 = _mm256_loadu_ps(v + j * stride + 8 * w);
      const __m256 v1 = _mm256_loadu_ps(v + (j + 1) * stride + 8 * w);
      for (int r = 0; r < R; ++r) {
        even[r][w] = _mm256_fmadd_ps(_mm256_broadcast_ss(p + r * p_stride + j), v0, even[r][w]);
        odd[r][w] = _mm256_fmadd_ps(_mm256_broadcast_ss(p + r * p_stride + j + 1), v1, odd[r][w]);
      }
    }
  }
  if (j < L) {
    for (int w = 0; w < W; ++w) {
      const __m256 v0 = _mm256_loadu_ps(v + j * stride + 8 * w);
      for (int r = 0; r < R; ++r) {
        even[r][w] = _mm256_fmadd_ps(_mm256_broadcast_ss(p + r * p_stride + j), v0, even[r][w]);
      }
    }
  }
  for (int r = 0; r < R; ++r) {
    for (int w = 0; w < W; ++w) {
      _mm256_storeu_ps(out + r * out_stride + 8 * w,
                       _mm256_mul_ps(_mm256_add_ps(even[r][w], odd[r][w]), scale[r]));
    }
  }
}

// WeightedSum over all `width` channels, 16 at a time.
template <int R>
ANYRIG_AVX2 inline void WeightedRows(const float* p, int64_t p_stride, const float* v,
                                     int64_t stride, int64_t L, int64_t width,
                                     const __m256* scale, float* out, int64_t out_stride) {
  int64_t c = 0;
  for (; c + 16 <= width; c += 16) WeightedSum<R, 2>(p, p_stride, v + c, stride, L, scale, out + c, out_stride);
  if (c < width) WeightedSum<R, 1>(p, p_stride, v + c, stride, L, scale, out + c, out_stride);
}

// rows[j][c] (rows `stride` apart, j < L, c < width) -> out[c][j], each row of out `padded`
// floats, zero beyond L: K or V transposed so a score row is whole-vector FMAs.
ANYRIG_AVX2 inline void TransposePadded(const float* rows, int64_t stride, int64_t L,
                                        int64_t width, int64_t padded, float* out) {
  for (int64_t c = 0; c < width; ++c) {
    float* row = out + c * padded;
    for (int64_t j = 0; j < L; ++j) row[j] = rows[j * stride + c];
    for (int64_t j = L; j < padded; ++j) row[j] = 0.0f;
  }
}

// One head of one sequence: out[i] = softmax_j(scale * q[i] . k[j]) v[j]. Rows of q, k, v
// and out are `stride` / `out_stride` floats apart. `kt` holds width x padded floats, `s`
// 2 x padded floats (padded = L rounded up to 8). With `probabilities` (L x L), the softmax
// is kept there for the backward pass. Rows go in pairs, which share every load of K and V.
ANYRIG_AVX2 void AttendOneHead(const float* q, const float* k, const float* v, int64_t stride,
                               float* out, int64_t out_stride, int64_t L, int64_t width,
                               float scale, float* kt, float* s, float* probabilities) {
  const int64_t padded = (L + 7) / 8 * 8, blocks = padded / 8;
  TransposePadded(k, stride, L, width, padded, kt);
  const __m256 vscale = _mm256_set1_ps(scale);
  const __m256 last_valid = _mm256_castsi256_ps(_mm256_cmpgt_epi32(
      _mm256_set1_epi32(static_cast<int>(L - (blocks - 1) * 8)),
      _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)));
  for (int64_t i = 0; i < L; i += 2) {
    const int rows = i + 1 < L ? 2 : 1;
    const float* qi = q + i * stride;
    if (rows == 2) {
      ScoreRows<2>(qi, stride, kt, padded, blocks, width, vscale, s, padded);
    } else {
      ScoreRows<1>(qi, stride, kt, padded, blocks, width, vscale, s, padded);
    }
    __m256 inv_sum[2];
    for (int r = 0; r < rows; ++r) {
      float* sr = s + r * padded;
      inv_sum[r] = SoftmaxNumerators(sr, blocks, last_valid);
      if (probabilities == nullptr) continue;
      float* p = probabilities + (i + r) * L;
      int64_t j = 0;
      for (; j + 8 <= L; j += 8) _mm256_storeu_ps(p + j, _mm256_mul_ps(_mm256_loadu_ps(sr + j), inv_sum[r]));
      for (; j < L; ++j) p[j] = sr[j] * _mm256_cvtss_f32(inv_sum[r]);
    }
    float* oi = out + i * out_stride;
    if (rows == 2) {
      WeightedRows<2>(s, padded, v, stride, L, width, inv_sum, oi, out_stride);
    } else {
      WeightedRows<1>(s, padded, v, stride, L, width, inv_sum, oi, out_stride);
    }
  }
}

// rows[j] += weights[j] * x over j < L: rows `stride` floats apart, x and each row `width`
// floats.
ANYRIG_AVX2 inline void AddScaledRow(const float* weights, const float* x, float* rows,
                                     int64_t stride, int64_t L, int64_t width) {
  for (int64_t j = 0; j < L; ++j) {
    const __m256 w = _mm256_broadcast_ss(weights + j);
    float* row = rows + j * stride;
    for (int64_t c = 0; c < width; c += 8) {
      _mm256_storeu_ps(row + c, _mm256_fmadd_ps(w, _mm256_loadu_ps(x + c), _mm256_loadu_ps(row + c)));
    }
  }
}

// The backward pass of AttendOneHead from its kept softmax P (L x L) and the output's
// gradient g (rows `out_stride` apart): with dP = g V^T and dS = P * (dP - rowsum(P * dP)),
// dq = scale dS K, dk = scale dS^T Q, dv = P^T g. dq, dk, dv (rows `stride` apart) start at
// zero. `vt` holds width x padded floats, `p` and `ds` padded floats.
ANYRIG_AVX2 void AttendOneHeadBackward(const float* q, const float* k, const float* v,
                                       const float* probabilities, const float* g,
                                       int64_t stride, int64_t out_stride, int64_t L,
                                       int64_t width, float scale, float* dq, float* dk,
                                       float* dv, float* vt, float* p, float* ds) {
  const int64_t padded = (L + 7) / 8 * 8, blocks = padded / 8;
  TransposePadded(v, stride, L, width, padded, vt);
  for (int64_t j = L; j < padded; ++j) p[j] = 0.0f;
  const __m256 one = _mm256_set1_ps(1.0f);
  for (int64_t i = 0; i < L; ++i) {
    const float* gi = g + i * out_stride;
    std::memcpy(p, probabilities + i * L, static_cast<size_t>(L) * sizeof(float));
    ScoreRows<1>(gi, out_stride, vt, padded, blocks, width, one, ds, padded);  // ds = g[i] . v[j]
    __m256 vdot = _mm256_setzero_ps();
    for (int64_t b = 0; b < blocks; ++b) {
      vdot = _mm256_fmadd_ps(_mm256_loadu_ps(p + 8 * b), _mm256_loadu_ps(ds + 8 * b), vdot);
    }
    const __m256 dot = _mm256_set1_ps(HorizontalSum(vdot)), vscale = _mm256_set1_ps(scale);
    for (int64_t b = 0; b < blocks; ++b) {  // ds = scale * P * (dP - dot), 0 in the padding
      const __m256 centred = _mm256_sub_ps(_mm256_loadu_ps(ds + 8 * b), dot);
      _mm256_storeu_ps(ds + 8 * b,
                       _mm256_mul_ps(_mm256_mul_ps(_mm256_loadu_ps(p + 8 * b), centred), vscale));
    }
    WeightedRows<1>(ds, padded, k, stride, L, width, &one, dq + i * stride, stride);  // dq[i] = sum_j ds[j] k[j]
    AddScaledRow(ds, q + i * stride, dk, stride, L, width);  // dk[j] += ds[j] q[i]
    AddScaledRow(p, gi, dv, stride, L, width);               // dv[j] += P[i][j] g[i]
  }
}

}  // namespace

bool FusedAttentionAvailable() {
  static const bool available = [] {
    const char* setting = std::getenv("ANYRIG_FUSED_ATTENTION");
    if (setting != nullptr && std::strcmp(setting, "0") == 0) return false;
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  }();
  return available;
}

bool FusedAttentionFits(const torch::Tensor& projected) {
  return projected.device().is_cpu() && projected.scalar_type() == torch::kFloat &&
         projected.dim() == 5 && projected.size(2) == 3 && projected.size(1) > 0 &&
         projected.size(4) > 0 && projected.size(4) % 8 == 0 && projected.is_contiguous();
}

namespace {

// Sizes and strides of a [N, L, 3, H, width] projection and its [N, L, H * width] output.
struct HeadLayout {
  explicit HeadLayout(const torch::Tensor& projected)
      : N(projected.size(0)), L(projected.size(1)), H(projected.size(3)),
        width(projected.size(4)), stride(3 * H * width), out_stride(H * width),
        padded((L + 7) / 8 * 8) {}
  // per-thread scratch of the kernels: a transposed K or V and two padded rows
  size_t scratch_floats() const { return static_cast<size_t>((width + 2) * padded); }
  const int64_t N, L, H, width, stride, out_stride, padded;
};

// The kernel over every (sequence, head) pair, split over the intra-op threads. Returns the
// output and, when `keep_probabilities`, the softmax [N, H, L, L] for the backward pass.
std::pair<torch::Tensor, torch::Tensor> Forward(const torch::Tensor& projected, double scale,
                                                bool keep_probabilities) {
  RECORD_FUNCTION("anyrig::fused_attention", std::vector<c10::IValue>());  // a profile row
  const HeadLayout layout(projected);
  const int64_t N = layout.N, L = layout.L, H = layout.H, width = layout.width;
  const int64_t stride = layout.stride, out_stride = layout.out_stride, padded = layout.padded;
  torch::Tensor out = torch::empty({N, L, H * width}, projected.options());
  torch::Tensor probabilities;
  if (keep_probabilities) probabilities = torch::empty({N, H, L, L}, projected.options());
  const float* in = projected.data_ptr<float>();
  float* result = out.data_ptr<float>();
  float* kept = keep_probabilities ? probabilities.data_ptr<float>() : nullptr;
  const float scale_f = static_cast<float>(scale);
  at::parallel_for(0, N * H, 8, [&](int64_t first, int64_t last) {
    std::vector<float> scratch(layout.scratch_floats());
    for (int64_t index = first; index < last; ++index) {
      const int64_t n = index / H, h = index % H;
      const float* sequence = in + n * L * stride + h * width;
      AttendOneHead(sequence, sequence + H * width, sequence + 2 * H * width, stride,
                    result + n * L * out_stride + h * width, out_stride, L, width, scale_f,
                    scratch.data(), scratch.data() + width * padded,
                    kept == nullptr ? nullptr : kept + index * L * L);
    }
  });
  return {out, probabilities};
}

torch::Tensor Backward(const torch::Tensor& projected, const torch::Tensor& probabilities,
                       const torch::Tensor& grad_out, double scale) {
  RECORD_FUNCTION("anyrig::fused_attention_backward", std::vector<c10::IValue>());
  const HeadLayout layout(projected);
  const int64_t N = layout.N, L = layout.L, H = layout.H, width = layout.width;
  const int64_t stride = layout.stride, out_stride = layout.out_stride, padded = layout.padded;
  torch::Tensor grad = torch::zeros_like(projected);
  const float* in = projected.data_ptr<float>();
  const float* kept = probabilities.data_ptr<float>();
  const float* g = grad_out.data_ptr<float>();
  float* result = grad.data_ptr<float>();
  const float scale_f = static_cast<float>(scale);
  at::parallel_for(0, N * H, 8, [&](int64_t first, int64_t last) {
    std::vector<float> scratch(layout.scratch_floats());
    for (int64_t index = first; index < last; ++index) {
      const int64_t n = index / H, h = index % H;
      const int64_t offset = n * L * stride + h * width;
      const float* sequence = in + offset;
      float* d = result + offset;
      AttendOneHeadBackward(sequence, sequence + H * width, sequence + 2 * H * width,
                            kept + index * L * L, g + n * L * out_stride + h * width, stride,
                            out_stride, L, width, scale_f, d, d + H * width, d + 2 * H * width,
                            scratch.data(), scratch.data() + width * padded,
                            scratch.data() + (width + 1) * padded);
    }
  });
  return grad;
}

// The kernel as an autograd node: the forward keeps the softmax, the backward is the fused
// AttendOneHeadBackward.
class FusedAttentionFunction : public torch::autograd::Function<FusedAttentionFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* context,
                               const torch::Tensor& projected, double scale) {
    auto [out, probabilities] = Forward(projected, scale, /*keep_probabilities=*/true);
    context->save_for_backward({projected, probabilities});
    context->saved_data["scale"] = scale;
    return out;
  }

  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* context,
                                               torch::autograd::tensor_list grad_outputs) {
    const torch::autograd::variable_list saved = context->get_saved_variables();
    const torch::Tensor grad = Backward(saved[0], saved[1], grad_outputs[0].contiguous(),
                                        context->saved_data["scale"].toDouble());
    return {grad, torch::Tensor()};
  }
};

}  // namespace

torch::Tensor FusedSelfAttention(const torch::Tensor& projected, double scale) {
  TORCH_CHECK(FusedAttentionAvailable() && FusedAttentionFits(projected),
              "FusedSelfAttention: needs AVX2 + FMA and a contiguous float [N, L, 3, H, 8k] input");
  if (at::GradMode::is_enabled() && projected.requires_grad()) {
    return FusedAttentionFunction::apply(projected, scale);
  }
  return Forward(projected, scale, /*keep_probabilities=*/false).first;
}

}  // namespace anyrig::tokenizer
