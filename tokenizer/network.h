// The SATA network (DESIGN.md section 4) in the PyTorch C++ frontend: projections, semantic-
// aware modulation, spatio-temporal interleaved blocks, spatial max-pool, temporal down- and
// up-sampling, the bottleneck (residual VQ or VAE) and the broadcast decoder. One rig per call:
// a batch is [B, T, J, D] dense tensors of one rig, so no padding and no joint limit.
#pragma once

#include <torch/torch.h>

#include "tokenizer/config.h"
#include "tokenizer/quantizer.h"
#include "tokenizer/rig_tensors.h"

namespace anyrig::tokenizer {

// Multi-head self-attention over the second-to-last axis of [N, L, d].
class SelfAttentionImpl : public torch::nn::Module {
 public:
  SelfAttentionImpl(int width, int heads);
  torch::Tensor forward(const torch::Tensor& x);  // [N, L, d] -> [N, L, d]

 private:
  int heads_;
  torch::nn::Linear in_proj_{nullptr}, out_proj_{nullptr};
};
TORCH_MODULE(SelfAttention);

// Condition of every joint from its rig (z_s from [X_g; X_l], z_t from X_t) and the FiLM +
// gated residual that reshapes motion features with it.
class ModulationImpl : public torch::nn::Module {
 public:
  ModulationImpl(const ModelConfig& config);
  // z_m [B, T, J or 1, d] -> [B, T, J, d]
  torch::Tensor forward(const torch::Tensor& zm, const RigTensors& rig);

 private:
  ModelConfig config_;
  torch::nn::Sequential phi_s_{nullptr}, phi_c_{nullptr};
  torch::nn::Linear phi_t_{nullptr}, psi_{nullptr}, gate_{nullptr};
  torch::nn::LayerNorm norm_{nullptr};
};
TORCH_MODULE(Modulation);

// Spatial branch (GINE over the skeleton edges + spatial transformer, summed, MLP) then the
// temporal branch (transformer over each joint's frames, sinusoidal positions, MLP).
class InterleavedBlockImpl : public torch::nn::Module {
 public:
  InterleavedBlockImpl(const ModelConfig& config);
  // h [B, T, J, d], positions [T, d] -> [B, T, J, d]
  torch::Tensor forward(const torch::Tensor& h, const RigTensors& rig,
                        const torch::Tensor& positions);

 private:
  ModelConfig config_;
  torch::nn::Sequential gine_mlp_{nullptr}, spatial_mlp_{nullptr}, temporal_mlp_{nullptr};
  torch::nn::Linear edge_{nullptr};
  torch::Tensor eps_;
  SelfAttention spatial_attention_{nullptr}, temporal_attention_{nullptr};
  torch::nn::LayerNorm norm_[4] = {nullptr, nullptr, nullptr, nullptr};
};
TORCH_MODULE(InterleavedBlock);

struct EncodeResult {
  torch::Tensor latent;   // [B, T', L] what the bottleneck quantises (rvq) or samples (vae)
  torch::Tensor logvar;   // vae only: [B, T', L]
};

class SataNetworkImpl : public torch::nn::Module {
 public:
  explicit SataNetworkImpl(const TokenizerConfig& config);

  // Normalised F_m [B, T, J, 26] of `rig` -> latent [B, T / downsample, L].
  EncodeResult Encode(const torch::Tensor& features, const RigTensors& rig);
  // Latent [B, T', L] -> normalised output features [B, T' * downsample, J, 14] on `rig`.
  torch::Tensor Decode(const torch::Tensor& latent, const RigTensors& rig);

  ResidualQuantizer& quantizer() { return quantizer_; }
  const TokenizerConfig& config() const { return config_; }
  int latent_width() const { return latent_width_; }

 private:
  TokenizerConfig config_;
  int latent_width_;
  torch::nn::Sequential encoder_input_{nullptr}, decoder_input_{nullptr}, head_{nullptr};
  Modulation encoder_modulation_{nullptr}, decoder_modulation_{nullptr};
  torch::nn::ModuleList encoder_blocks_{nullptr}, decoder_blocks_{nullptr};
  torch::nn::Linear to_latent_{nullptr};
  torch::nn::Sequential down_{nullptr}, up_{nullptr};
  torch::nn::Linear vae_head_{nullptr};
  ResidualQuantizer quantizer_{nullptr};
  torch::Tensor positions_;  // [max_frames, d]
};
TORCH_MODULE(SataNetwork);

// Forward FLOPs of one window of `frames` frames on a rig of `joints` joints (matrix products
// only: linear layers, attention scores, convolutions), for `anyrig model info`.
double ForwardFlopsPerWindow(const TokenizerConfig& config, int frames, int joints);

}  // namespace anyrig::tokenizer
