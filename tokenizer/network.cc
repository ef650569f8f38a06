#include "tokenizer/network.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "skeleton/features.h"
#include "tokenizer/attention_kernel.h"

namespace anyrig::tokenizer {

namespace nn = torch::nn;

namespace {

nn::Sequential Mlp(int in, int hidden, int out) {
  return nn::Sequential(nn::Linear(in, hidden), nn::GELU(), nn::Linear(hidden, out));
}

// x W^T + b over the last dimension with the bias added inside the GEMM (addmm). LibTorch's
// Linear does that only for 2-D input; on [B, T, J, d] activations it runs a GEMM and then a
// separate pass over the output for the bias.
torch::Tensor Affine(const nn::LinearImpl& linear, const torch::Tensor& x) {
  if (!linear.bias.defined()) return torch::matmul(x, linear.weight.t());
  if (x.dim() == 2) return torch::addmm(linear.bias, x, linear.weight.t());
  std::vector<int64_t> sizes = x.sizes().vec();
  const torch::Tensor y =
      torch::addmm(linear.bias, x.reshape({-1, sizes.back()}), linear.weight.t());
  sizes.back() = y.size(1);
  return y.view(sizes);
}

torch::Tensor Affine(const nn::Linear& linear, const torch::Tensor& x) { return Affine(*linear, x); }

// The Linear, GELU, Linear of Mlp(), through Affine.
torch::Tensor MlpForward(const nn::Sequential& mlp, const torch::Tensor& x) {
  const torch::Tensor hidden = torch::gelu(Affine(*mlp->ptr(0)->as<nn::LinearImpl>(), x));
  return Affine(*mlp->ptr(2)->as<nn::LinearImpl>(), hidden);
}

// [J, C] -> [J, C * 2 * freqs]: sin and cos of each coordinate at 2^k * pi.
torch::Tensor Sinusoid(const torch::Tensor& x, int freqs) {
  const torch::Tensor f = torch::pow(2.0, torch::arange(freqs, torch::kFloat)) * M_PI;
  const torch::Tensor a = x.unsqueeze(-1) * f;  // [J, C, F]
  return torch::cat({a.sin(), a.cos()}, -1).flatten(-2);
}

torch::Tensor PositionTable(int frames, int width) {
  const torch::Tensor pos = torch::arange(frames, torch::kFloat).unsqueeze(1);
  const torch::Tensor div =
      torch::pow(10000.0, torch::arange(0, width, 2, torch::kFloat) / static_cast<double>(width));
  const torch::Tensor angle = pos / div;
  return torch::cat({angle.sin(), angle.cos()}, -1);  // [frames, width]
}

}  // namespace

SelfAttentionImpl::SelfAttentionImpl(int width, int heads) : heads_(heads) {
  in_proj_ = register_module("in_proj", nn::Linear(width, 3 * width));
  out_proj_ = register_module("out_proj", nn::Linear(width, width));
}

torch::Tensor SelfAttentionImpl::forward(const torch::Tensor& x) {
  const int64_t N = x.size(0), L = x.size(1), d = x.size(2), dh = d / heads_;
  // The scores are [N, H, L, L]: for a rig of thousands of joints that is gigabytes, so the
  // sequences go through in chunks whose scores stay under kMaxScoreBytes (bounded memory,
  // the same result). Ordinary rigs run in one chunk.
  constexpr int64_t kMaxScoreBytes = 256LL << 20;
  const int64_t per_sequence = std::max<int64_t>(1, heads_ * L * L * 4);
  const int64_t chunk = std::max<int64_t>(1, kMaxScoreBytes / per_sequence);
  if (N > chunk) {
    std::vector<torch::Tensor> parts;
    for (int64_t start = 0; start < N; start += chunk) {
      parts.push_back(forward(x.narrow(0, start, std::min(chunk, N - start))));
    }
    return torch::cat(parts);
  }
  const double scale = 1.0 / std::sqrt(static_cast<double>(dh));
  const torch::Tensor projected = Affine(in_proj_, x).view({N, L, 3, heads_, dh});
  if (FusedAttentionAvailable() && FusedAttentionFits(projected)) {
    return Affine(out_proj_, FusedSelfAttention(projected, scale));
  }
  if (!at::GradMode::is_enabled()) {
    // Inference without the fused kernel: each head's q, k and v are strided views of the
    // projection (no copies), and the heads run in parallel: LibTorch's CPU bmm loops over its
    // batch of small matrices on one thread. (Not baddbmm with beta 0 for the scale: its small-matrix CPU kernel then
    // multiplies an uninitialised result by 0, which gives NaN where that memory held one.)
    const torch::Tensor out = torch::empty({N, L, d}, x.options());
    at::parallel_for(0, heads_, 1, [&](int64_t first, int64_t last) {
      for (int64_t h = first; h < last; ++h) {
        const torch::Tensor q = projected.select(2, 0).select(2, h);  // [N, L, dh]
        const torch::Tensor k = projected.select(2, 1).select(2, h);
        const torch::Tensor v = projected.select(2, 2).select(2, h);
        const torch::Tensor scores = torch::bmm(q, k.transpose(1, 2)).mul_(scale).softmax(-1);
        out.narrow(2, h * dh, dh).copy_(torch::bmm(scores, v));
      }
    });
    return Affine(out_proj_, out);
  }
  // [N, L, 3, H, dh] -> 3 x [N, H, L, dh]
  // unbind, not three selects: backward then writes one gradient instead of three full ones
  const std::vector<torch::Tensor> qkv = projected.permute({2, 0, 3, 1, 4}).unbind(0);
  const torch::Tensor q = qkv[0] * scale;
  const torch::Tensor scores = torch::matmul(q, qkv[1].transpose(-2, -1)).softmax(-1);
  const torch::Tensor out = torch::matmul(scores, qkv[2]);  // [N, H, L, dh]
  return Affine(out_proj_, out.transpose(1, 2).reshape({N, L, d}));
}

ModulationImpl::ModulationImpl(const ModelConfig& c) : config_(c) {
  const int d = c.width;
  phi_s_ = register_module("phi_s", Mlp(6 * 2 * c.sinusoid_freqs, d, d));
  phi_t_ = register_module("phi_t", nn::Linear(c.text_dim, d));
  phi_c_ = register_module("phi_c", Mlp(c.text ? 2 * d : d, d, d));
  psi_ = register_module("psi", nn::Linear(d, 2 * d));
  gate_ = register_module("gate", nn::Linear(d, d));
  norm_ = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({d})));
}

torch::Tensor ModulationImpl::forward(const torch::Tensor& zm, const RigTensors& rig) {
  const torch::Tensor zs = MlpForward(phi_s_, Sinusoid(rig.static_input, config_.sinusoid_freqs));
  const torch::Tensor c = MlpForward(
      phi_c_, config_.text ? torch::cat({zs, Affine(phi_t_, rig.text)}, -1) : zs);  // [J, d]
  const int64_t J = rig.num_joints;
  const auto full = [&](const torch::Tensor& t) {
    return t.size(2) == J ? t : t.expand({t.size(0), t.size(1), J, t.size(3)});
  };
  if (!config_.modulation) return full(zm) + c;  // ablation: the condition is only added
  const torch::Tensor gb = Affine(psi_, c);
  const torch::Tensor gamma = gb.narrow(-1, 0, config_.width), beta = gb.narrow(-1, config_.width, config_.width);
  const torch::Tensor x = norm_(zm) * (1 + gamma) + beta;  // broadcasts [B,T,1|J,d] with [J,d]
  return zm + torch::sigmoid(Affine(gate_, c)) * x;
}

InterleavedBlockImpl::InterleavedBlockImpl(const ModelConfig& c) : config_(c) {
  const int d = c.width, ff = c.ff_mult * c.width;
  gine_mlp_ = register_module("gine_mlp", Mlp(d, d, d));
  edge_ = register_module("edge", nn::Linear(kEdgeFeatureDim, d));
  eps_ = register_parameter("gine_eps", torch::zeros({1}));
  spatial_attention_ = register_module("spatial_attention", SelfAttention(d, c.heads));
  spatial_mlp_ = register_module("spatial_mlp", Mlp(d, ff, d));
  temporal_attention_ = register_module("temporal_attention", SelfAttention(d, c.heads));
  temporal_mlp_ = register_module("temporal_mlp", Mlp(d, ff, d));
  for (int i = 0; i < 4; ++i) {
    norm_[i] = register_module("norm" + std::to_string(i), nn::LayerNorm(nn::LayerNormOptions({d})));
  }
}

torch::Tensor InterleavedBlockImpl::forward(const torch::Tensor& h_in, const RigTensors& rig,
                                            const torch::Tensor& positions) {
  const int64_t B = h_in.size(0), T = h_in.size(1), J = h_in.size(2), d = h_in.size(3);
  // Residual sums. Without autograd they go in place into a tensor this block made (one
  // allocation and pass fewer each); with it, h must stay as it is for the LayerNorm backward.
  const bool in_place = !at::GradMode::is_enabled();
  torch::Tensor h = h_in;
  const auto add = [&](const torch::Tensor& r) {
    if (in_place && !h.is_same(h_in)) {
      h.add_(r);
    } else {
      h = h + r;
    }
  };
  const torch::Tensor x = norm_[0](h);
  if (config_.gnn && rig.edge_source.numel() > 0) {
    // GINE: messages relu(x_src + W e) summed at each target, then MLP((1 + eps) x + sum).
    const torch::Tensor message = torch::relu(x.index_select(2, rig.edge_source) +
                                              Affine(edge_, rig.edge_features));  // [B,T,E,d]
    const torch::Tensor sum = torch::zeros_like(x).index_add_(2, rig.edge_target, message);
    add(MlpForward(gine_mlp_, (1 + eps_) * x + sum));
  } else if (config_.gnn) {
    add(MlpForward(gine_mlp_, (1 + eps_) * x));
  }
  if (config_.spatial_transformer) {
    add(spatial_attention_(x.reshape({B * T, J, d})).view({B, T, J, d}));
  }
  add(MlpForward(spatial_mlp_, norm_[1](h)));
  if (config_.temporal_transformer) {
    const torch::Tensor xt = (norm_[2](h) + positions.narrow(0, 0, T).unsqueeze(1))
                                 .permute({0, 2, 1, 3})
                                 .reshape({B * J, T, d});
    add(temporal_attention_(xt).view({B, J, T, d}).permute({0, 2, 1, 3}));
  }
  add(MlpForward(temporal_mlp_, norm_[3](h)));
  return h;
}

SataNetworkImpl::SataNetworkImpl(const TokenizerConfig& config) : config_(config) {
  const ModelConfig& m = config.model;
  const BottleneckConfig& b = config.bottleneck;
  const int d = m.width;
  latent_width_ = b.kind == "rvq" ? b.latent_dim : b.vae_dim;
  const int L = latent_width_;
  encoder_input_ = register_module("encoder_input", Mlp(kDynamicFeatureDim, d, d));
  encoder_modulation_ = register_module("encoder_modulation", Modulation(m));
  encoder_blocks_ = register_module("encoder_blocks", nn::ModuleList());
  for (int i = 0; i < m.encoder_blocks; ++i) encoder_blocks_->push_back(InterleavedBlock(m));
  to_latent_ = register_module("to_latent", nn::Linear(d, L));
  down_ = register_module("down", nn::Sequential());
  up_ = register_module("up", nn::Sequential());
  const int halvings = b.downsample == 8 ? 3 : b.downsample == 4 ? 2 : b.downsample == 2 ? 1 : 0;
  for (int i = 0; i < halvings; ++i) {
    if (i > 0) down_->push_back(nn::GELU());
    down_->push_back(nn::Conv1d(nn::Conv1dOptions(L, L, 4).stride(2).padding(1)));
    if (i > 0) up_->push_back(nn::GELU());
    up_->push_back(nn::ConvTranspose1d(nn::ConvTranspose1dOptions(L, L, 4).stride(2).padding(1)));
  }
  if (b.kind == "vae") {
    vae_head_ = register_module("vae_head", nn::Linear(L, 2 * L));
  } else {
    BottleneckConfig q = b;
    quantizer_ = register_module("quantizer", ResidualQuantizer(q));
  }
  decoder_input_ = register_module("decoder_input", Mlp(L, d, d));
  decoder_modulation_ = register_module("decoder_modulation", Modulation(m));
  decoder_blocks_ = register_module("decoder_blocks", nn::ModuleList());
  for (int i = 0; i < m.decoder_blocks; ++i) decoder_blocks_->push_back(InterleavedBlock(m));
  head_ = register_module("head", Mlp(d, d, kOutputFeatureDim));
  positions_ = register_buffer("positions", PositionTable(m.max_frames, d));
}

EncodeResult SataNetworkImpl::Encode(const torch::Tensor& features, const RigTensors& rig) {
  TORCH_CHECK(features.dim() == 4 && features.size(2) == rig.num_joints &&
                  features.size(3) == kDynamicFeatureDim,
              "Encode: expected features [B, T, ", rig.num_joints, ", 26], got ", features.sizes());
  const int64_t T = features.size(1);
  TORCH_CHECK(T % config_.bottleneck.downsample == 0 && T <= config_.model.max_frames,
              "Encode: ", T, " frames; need a multiple of ", config_.bottleneck.downsample,
              " up to ", config_.model.max_frames);
  torch::Tensor h = encoder_modulation_(MlpForward(encoder_input_, features), rig);
  for (const auto& block : *encoder_blocks_) {
    h = block->as<InterleavedBlock>()->forward(h, rig, positions_);
  }
  // Spatial max-pool: one vector per frame, whatever the rig.
  torch::Tensor z = Affine(to_latent_, std::get<0>(h.max(2)));  // [B, T, L]
  if (!down_->is_empty()) z = down_->forward(z.transpose(1, 2)).transpose(1, 2);
  EncodeResult result;
  if (config_.bottleneck.kind == "vae") {
    const torch::Tensor stats = Affine(vae_head_, z);
    result.latent = stats.narrow(-1, 0, latent_width_);
    result.logvar = stats.narrow(-1, latent_width_, latent_width_);
  } else {
    result.latent = z;
  }
  return result;
}

torch::Tensor SataNetworkImpl::Decode(const torch::Tensor& latent, const RigTensors& rig) {
  TORCH_CHECK(latent.dim() == 3 && latent.size(2) == latent_width_, "Decode: expected [B, T', ",
              latent_width_, "], got ", latent.sizes());
  torch::Tensor z = latent;
  if (!up_->is_empty()) z = up_->forward(z.transpose(1, 2)).transpose(1, 2);  // [B, T, L]
  const int64_t T = z.size(1);
  TORCH_CHECK(T <= config_.model.max_frames, "Decode: ", T, " frames > max_frames");
  // The projection is the same for every joint, so it runs once per frame, then broadcasts.
  torch::Tensor h = decoder_modulation_(MlpForward(decoder_input_, z).unsqueeze(2), rig);
  for (const auto& block : *decoder_blocks_) {
    h = block->as<InterleavedBlock>()->forward(h, rig, positions_);
  }
  return MlpForward(head_, h);  // [B, T, J, 14]
}

double ForwardFlopsPerWindow(const TokenizerConfig& config, int frames, int joints) {
  const ModelConfig& m = config.model;
  const double d = m.width, ff = m.ff_mult * m.width, T = frames, J = joints;
  const double tokens = T * J, E = 2.0 * (joints - 1);
  const double L = config.bottleneck.kind == "rvq" ? config.bottleneck.latent_dim
                                                    : config.bottleneck.vae_dim;
  auto lin = [](double rows, double in, double out) { return 2.0 * rows * in * out; };
  double block = 0;
  if (m.gnn) block += lin(T * E, 2, d) + 2 * lin(tokens, d, d);
  if (m.spatial_transformer) block += lin(tokens, d, 4 * d) + 2 * 2 * T * J * J * d;
  block += 2 * lin(tokens, d, ff);
  if (m.temporal_transformer) block += lin(tokens, d, 4 * d) + 2 * 2 * J * T * T * d;
  block += 2 * lin(tokens, d, ff);
  const double modulation = lin(J, 6 * 2 * m.sinusoid_freqs, d) + lin(J, d, d) +
                            lin(J, m.text_dim, d) + lin(J, 2 * d, d) + lin(J, d, d) +
                            lin(J, d, 3 * d);
  double total = 2 * modulation;
  total += lin(tokens, kDynamicFeatureDim, d) + lin(tokens, d, d);            // encoder input
  total += (m.encoder_blocks + m.decoder_blocks) * block;
  total += lin(T, d, L);                                                    // to latent
  int ds = config.bottleneck.downsample;
  double t = T;
  while (ds > 1) {                                                          // convs, both ways
    t /= 2;
    total += 2 * lin(t, 4 * L, L);
    ds /= 2;
  }
  if (config.bottleneck.kind == "rvq") {
    total += lin(T / config.bottleneck.downsample * config.bottleneck.layers, L,
                 config.bottleneck.codebook_size);
  }
  total += lin(T, L, d) + lin(T, d, d);                                     // decoder input
  total += lin(tokens, d, d) + lin(tokens, d, kOutputFeatureDim);           // head
  return total;
}

}  // namespace anyrig::tokenizer
