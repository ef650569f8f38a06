// Residual vector quantizer (DESIGN.md section 4): `layers` codebooks of `codebook_size`
// codes, each quantising what the previous layers left; EMA codebook updates, data
// initialisation, dead-code reset, quantizer dropout and a straight-through estimator.
//
// Training splits a step in two so that data-parallel ranks can agree on the codebooks:
// forward() collects per-layer usage statistics, then ApplyUpdate() (after the ranks have
// summed those statistics) moves the codebooks.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "tokenizer/config.h"

namespace anyrig::tokenizer {

// What one training forward saw, per layer: to be summed across ranks, then applied.
struct CodebookStatistics {
  torch::Tensor counts;     // [Q, K] assignments per code
  torch::Tensor sums;       // [Q, K, D] sum of the residuals assigned to each code
  torch::Tensor samples;    // [Q, S, D] residuals to draw reset codes and the data init from
  bool empty() const { return !counts.defined(); }
};

struct QuantizeResult {
  torch::Tensor quantized;    // [N, D], straight-through (gradient flows to the input)
  torch::Tensor ids;          // [N, Q] int64 (layers beyond active_layers: -1)
  torch::Tensor commitment;   // scalar: mean ||z - sg(q)||^2 summed over the active layers
  CodebookStatistics statistics;  // training only
};

class ResidualQuantizerImpl : public torch::nn::Module {
 public:
  ResidualQuantizerImpl(const BottleneckConfig& config);

  // z [N, D]. active_layers in [1, Q]: the others contribute nothing (quantizer dropout).
  // With `collect`, usage statistics are returned for ApplyUpdate.
  QuantizeResult forward(const torch::Tensor& z, int active_layers, bool collect);
  // EMA update and dead-code reset from (summed) statistics; `generator` picks the residuals
  // reset codes are drawn from. The first call initialises the codebooks from the samples.
  void ApplyUpdate(const CodebookStatistics& statistics, at::Generator generator);
  // Sum of the codes of the first `layers` columns of ids [N, Q] -> [N, D]. Ids out of range
  // are a TORCH_CHECK error.
  torch::Tensor Lookup(const torch::Tensor& ids, int layers) const;

  // Per layer: perplexity of the EMA usage and the number of codes idle for at least half
  // of dead_code_steps.
  std::vector<double> Perplexity() const;
  std::vector<int> DeadCodes() const;
  bool initialized() const { return initialized_.item<bool>(); }
  int layers() const { return config_.layers; }
  int codebook_size() const { return config_.codebook_size; }

 private:
  BottleneckConfig config_;
  torch::Tensor codebooks_;     // [Q, K, D]
  torch::Tensor cluster_size_;  // [Q, K] EMA usage
  torch::Tensor embed_sum_;     // [Q, K, D] EMA of assigned sums
  torch::Tensor idle_steps_;    // [Q, K] updates since the code was last used
  torch::Tensor initialized_;   // [] bool
};
TORCH_MODULE(ResidualQuantizer);

}  // namespace anyrig::tokenizer
