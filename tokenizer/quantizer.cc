#include "tokenizer/quantizer.h"

#include <cmath>

namespace anyrig::tokenizer {

namespace {
constexpr int kSamplesPerLayer = 1024;  // residuals kept per layer for resets and init
}

ResidualQuantizerImpl::ResidualQuantizerImpl(const BottleneckConfig& config) : config_(config) {
  const int64_t Q = config.layers, K = config.codebook_size, D = config.latent_dim;
  codebooks_ = register_buffer("codebooks", torch::randn({Q, K, D}) * 0.1);
  cluster_size_ = register_buffer("cluster_size", torch::ones({Q, K}));
  embed_sum_ = register_buffer("embed_sum", codebooks_.clone());
  idle_steps_ = register_buffer("idle_steps", torch::zeros({Q, K}));
  initialized_ = register_buffer("initialized", torch::zeros({}, torch::kBool));
}

QuantizeResult ResidualQuantizerImpl::forward(const torch::Tensor& z, int active_layers,
                                              bool collect) {
  TORCH_CHECK(z.dim() == 2 && z.size(1) == config_.latent_dim, "quantizer: expected [N, ",
              config_.latent_dim, "], got ", z.sizes());
  const int Q = config_.layers;
  TORCH_CHECK(active_layers >= 1 && active_layers <= Q, "active_layers ", active_layers,
              " not in [1, ", Q, "]");
  const int64_t N = z.size(0), K = config_.codebook_size, D = config_.latent_dim;
  QuantizeResult result;
  result.ids = torch::full({N, Q}, -1, torch::kLong);
  result.commitment = torch::zeros({}, z.options());
  if (collect) {
    result.statistics.counts = torch::zeros({Q, K});
    result.statistics.sums = torch::zeros({Q, K, D});
    result.statistics.samples = torch::zeros({Q, std::min<int64_t>(N, kSamplesPerLayer), D});
  }
  torch::Tensor residual = z;
  torch::Tensor total = torch::zeros_like(z);
  for (int l = 0; l < active_layers; ++l) {
    const torch::Tensor book = codebooks_[l];  // [K, D]
    torch::Tensor ids;
    {
      torch::NoGradGuard no_grad;
      const torch::Tensor r = residual.detach();
      // |c|^2 - 2 r.c, the squared distance less |r|^2 (the same for every code), in one GEMM
      const torch::Tensor distance =
          torch::addmm(book.pow(2).sum(-1).unsqueeze(0), r, book.t(), 1.0, -2.0);  // [N, K]
      ids = distance.argmin(-1);
      if (collect) {
        result.statistics.counts[l].index_add_(0, ids, torch::ones({N}));
        result.statistics.sums[l].index_add_(0, ids, r);
        // evenly spaced rows: deterministic, and spread over the batch
        const int64_t S = result.statistics.samples.size(1);
        const torch::Tensor pick = torch::linspace(0, N - 1, S).to(torch::kLong);
        result.statistics.samples[l].copy_(r.index_select(0, pick));
      }
    }
    result.ids.select(1, l).copy_(ids);
    const torch::Tensor q = book.index_select(0, ids);  // [N, D], no gradient (buffer)
    result.commitment = result.commitment + (residual - q).pow(2).mean();
    total = total + q;
    residual = residual - q;
  }
  result.quantized = z + (total - z).detach();
  return result;
}

void ResidualQuantizerImpl::ApplyUpdate(const CodebookStatistics& s, at::Generator generator) {
  torch::NoGradGuard no_grad;
  const int Q = config_.layers;
  const double decay = config_.ema_decay, eps = 1e-5;
  if (!initialized()) {
    // Data init: each codebook starts from residuals the encoder actually produces (drawn
    // with replacement when the batch is smaller than the codebook), plus a little noise.
    for (int l = 0; l < Q; ++l) {
      const torch::Tensor pool = s.samples[l];
      const torch::Tensor pick = torch::randint(pool.size(0), {config_.codebook_size},
                                                generator, torch::kLong);
      const torch::Tensor init =
          pool.index_select(0, pick) +
          1e-3 * torch::randn(codebooks_[l].sizes(), generator, torch::kFloat);
      // usage as if every code were used equally, so none looks dead at the start; the EMA
      // sum is code x usage, so the next update leaves an unused code where it is
      const double usage = s.counts[l].sum().item<double>() / config_.codebook_size;
      codebooks_[l].copy_(init);
      embed_sum_[l].copy_(init * usage);
      cluster_size_[l].fill_(usage);
    }
    initialized_.fill_(true);
    return;
  }
  cluster_size_.mul_(decay).add_(s.counts, 1.0 - decay);
  idle_steps_.add_(1.0).masked_fill_(s.counts > 0, 0.0);
  embed_sum_.mul_(decay).add_(s.sums, 1.0 - decay);
  for (int l = 0; l < Q; ++l) {
    const torch::Tensor size = cluster_size_[l];
    const double n = size.sum().item<double>();
    const torch::Tensor smoothed = (size + eps) / (n + config_.codebook_size * eps) * n;
    codebooks_[l].copy_(embed_sum_[l] / smoothed.unsqueeze(-1));
    // Dead codes (unused for dead_code_steps updates): replaced by residuals of this step,
    // so every code stays in use even when the encoder moves away from where it was.
    const torch::Tensor dead = (idle_steps_[l] >= config_.dead_code_steps).nonzero().squeeze(-1);
    const int64_t n_dead = dead.size(0);
    if (n_dead > 0 && s.counts[l].sum().item<double>() > 0) {
      const torch::Tensor pool = s.samples[l];
      const torch::Tensor pick = torch::randint(pool.size(0), {n_dead}, generator, torch::kLong);
      const torch::Tensor fresh = pool.index_select(0, pick);
      const double usage = s.counts[l].sum().item<double>() / config_.codebook_size;
      codebooks_[l].index_copy_(0, dead, fresh);
      embed_sum_[l].index_copy_(0, dead, fresh * usage);
      cluster_size_[l].index_fill_(0, dead, usage);
      idle_steps_[l].index_fill_(0, dead, 0.0);
    }
  }
}

torch::Tensor ResidualQuantizerImpl::Lookup(const torch::Tensor& ids, int layers) const {
  TORCH_CHECK(ids.dim() == 2 && ids.size(1) >= layers && layers >= 1 && layers <= config_.layers,
              "token ids: expected [N, >= ", layers, "], got ", ids.sizes());
  const int64_t K = config_.codebook_size;
  torch::Tensor total = torch::zeros({ids.size(0), config_.latent_dim});
  for (int l = 0; l < layers; ++l) {
    const torch::Tensor column = ids.select(1, l).to(torch::kLong);
    TORCH_CHECK(column.numel() == 0 || (column.min().item<int64_t>() >= 0 &&
                                        column.max().item<int64_t>() < K),
                "token ids of layer ", l, " out of range [0, ", K, ")");
    total = total + codebooks_[l].index_select(0, column);
  }
  return total;
}

std::vector<double> ResidualQuantizerImpl::Perplexity() const {
  std::vector<double> out;
  for (int l = 0; l < config_.layers; ++l) {
    const torch::Tensor p = cluster_size_[l] / cluster_size_[l].sum();
    out.push_back(std::exp(-(p * (p + 1e-10).log()).sum().item<double>()));
  }
  return out;
}

std::vector<int> ResidualQuantizerImpl::DeadCodes() const {
  std::vector<int> out;
  for (int l = 0; l < config_.layers; ++l) {
    out.push_back(static_cast<int>(
        (idle_steps_[l] >= 0.5 * config_.dead_code_steps).sum().item<int64_t>()));
  }
  return out;
}

}  // namespace anyrig::tokenizer
