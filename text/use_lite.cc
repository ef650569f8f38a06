#include "text/use_lite.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

namespace anyrig::text {
namespace {

constexpr int kVocabRows = 8002;
constexpr int kTokenDim = 256;
constexpr int kFfnDim = 1536;
constexpr int kHeads = 4;
constexpr float kLayerNormEpsilon = 1e-6f;
constexpr float kMaskBias = -1e9f;    // added to attention logits of padding keys
constexpr float kL2Epsilon = 1e-12f;  // l2_normalize floor on the squared norm

torch::Tensor ToTensor(const FloatArray& array) {
  return torch::from_blob(const_cast<float*>(array.values.data()), array.shape, torch::kFloat32)
      .clone();
}

// TF's layer_norm: scale * (x - mean) * rsqrt(var + eps) + bias over the last axis.
torch::Tensor LayerNorm(const torch::Tensor& x, const torch::Tensor& scale,
                        const torch::Tensor& bias) {
  const torch::Tensor mean = x.mean(-1, /*keepdim=*/true);
  const torch::Tensor centered = x - mean;
  const torch::Tensor variance = centered.square().mean(-1, /*keepdim=*/true);
  return scale * torch::rsqrt(variance + kLayerNormEpsilon) * centered + bias;
}

}  // namespace

struct UseLite::Weights {
  struct Layer {
    torch::Tensor attention_norm_scale, attention_norm_bias;
    torch::Tensor qkv_weight, qkv_bias;            // [d, 3d], [3d]
    torch::Tensor output_weight, output_bias;      // [d, 512], [512]
    torch::Tensor residual_weight, residual_bias;  // layer 0 only: [256, 512]
    torch::Tensor ffn_norm_scale, ffn_norm_bias;
    torch::Tensor ffn_in_weight, ffn_in_bias, ffn_out_weight, ffn_out_bias;
  };
  torch::Tensor embeddings;      // [8002, 256]
  torch::Tensor inv_timescales;  // [128]
  Layer layers[2];
  torch::Tensor pooled_weight, pooled_bias;  // [512, 512], [512]
};

const std::map<std::string, std::vector<int64_t>>& UseLiteTensorShapes() {
  static const std::map<std::string, std::vector<int64_t>> shapes = [] {
    std::map<std::string, std::vector<int64_t>> s;
    s["embeddings"] = {kVocabRows, kTokenDim};
    s["timing/inv_timescales"] = {kTokenDim / 2};
    for (int l = 0; l < 2; ++l) {
      const std::string p = "layer" + std::to_string(l) + "/";
      const int64_t d = l == 0 ? kTokenDim : kEmbeddingDim;
      s[p + "attention_norm/scale"] = {d};
      s[p + "attention_norm/bias"] = {d};
      s[p + "qkv/weight"] = {d, 3 * d};
      s[p + "qkv/bias"] = {3 * d};
      s[p + "attention_output/weight"] = {d, kEmbeddingDim};
      s[p + "attention_output/bias"] = {kEmbeddingDim};
      if (l == 0) {
        s[p + "residual_projection/weight"] = {kTokenDim, kEmbeddingDim};
        s[p + "residual_projection/bias"] = {kEmbeddingDim};
      }
      s[p + "ffn_norm/scale"] = {kEmbeddingDim};
      s[p + "ffn_norm/bias"] = {kEmbeddingDim};
      s[p + "ffn_in/weight"] = {kEmbeddingDim, kFfnDim};
      s[p + "ffn_in/bias"] = {kFfnDim};
      s[p + "ffn_out/weight"] = {kFfnDim, kEmbeddingDim};
      s[p + "ffn_out/bias"] = {kEmbeddingDim};
    }
    s["pooled/weight"] = {kEmbeddingDim, kEmbeddingDim};
    s["pooled/bias"] = {kEmbeddingDim};
    return s;
  }();
  return shapes;
}

UseLite::UseLite(const std::map<std::string, FloatArray>& arrays)
    : weights_(std::make_unique<Weights>()) {
  auto get = [&](const std::string& name) {
    auto it = arrays.find(name);
    TORCH_CHECK(it != arrays.end(), "UseLite: tensor '", name, "' missing");
    TORCH_CHECK(it->second.shape == UseLiteTensorShapes().at(name), "UseLite: tensor '", name,
                "' has the wrong shape");
    return ToTensor(it->second);
  };
  weights_->embeddings = get("embeddings");
  weights_->inv_timescales = get("timing/inv_timescales");
  for (int l = 0; l < 2; ++l) {
    const std::string p = "layer" + std::to_string(l) + "/";
    Weights::Layer& layer = weights_->layers[l];
    layer.attention_norm_scale = get(p + "attention_norm/scale");
    layer.attention_norm_bias = get(p + "attention_norm/bias");
    layer.qkv_weight = get(p + "qkv/weight");
    layer.qkv_bias = get(p + "qkv/bias");
    layer.output_weight = get(p + "attention_output/weight");
    layer.output_bias = get(p + "attention_output/bias");
    if (l == 0) {
      layer.residual_weight = get(p + "residual_projection/weight");
      layer.residual_bias = get(p + "residual_projection/bias");
    }
    layer.ffn_norm_scale = get(p + "ffn_norm/scale");
    layer.ffn_norm_bias = get(p + "ffn_norm/bias");
    layer.ffn_in_weight = get(p + "ffn_in/weight");
    layer.ffn_in_bias = get(p + "ffn_in/bias");
    layer.ffn_out_weight = get(p + "ffn_out/weight");
    layer.ffn_out_bias = get(p + "ffn_out/bias");
  }
  weights_->pooled_weight = get("pooled/weight");
  weights_->pooled_bias = get("pooled/bias");
}

UseLite::~UseLite() = default;

std::vector<float> UseLite::Forward(const std::vector<std::vector<int>>& batch) const {
  torch::NoGradGuard no_grad;
  const int64_t batch_size = static_cast<int64_t>(batch.size());
  if (batch_size == 0) return {};
  int64_t length = 1;
  for (const auto& ids : batch) {
    length = std::max<int64_t>(length, std::min<int64_t>(ids.size(), kMaxTokens));
  }
  torch::Tensor ids = torch::zeros({batch_size, length}, torch::kLong);
  torch::Tensor lengths = torch::zeros({batch_size}, torch::kLong);
  {
    auto ids_access = ids.accessor<int64_t, 2>();
    for (int64_t b = 0; b < batch_size; ++b) {
      const int64_t n = std::min<int64_t>(batch[b].size(), kMaxTokens);
      lengths[b] = n;
      for (int64_t t = 0; t < n; ++t) {
        const int id = batch[b][t];
        TORCH_CHECK(id >= 0 && id < kVocabRows, "UseLite: token id ", id, " outside [0, ",
                    kVocabRows, ")");
        ids_access[b][t] = id;
      }
    }
  }
  const torch::Tensor positions = torch::arange(length, torch::kLong);
  const torch::Tensor mask = positions.unsqueeze(0) < lengths.unsqueeze(1);  // [B, L]
  const torch::Tensor mask_f = mask.to(torch::kFloat32).unsqueeze(-1);       // [B, L, 1]

  const Weights& w = *weights_;
  // Timing signal [L, 256]: sin then cos of position * inverse timescale.
  const torch::Tensor scaled =
      positions.to(torch::kFloat32).unsqueeze(1) * w.inv_timescales.unsqueeze(0);
  const torch::Tensor signal = torch::cat({torch::sin(scaled), torch::cos(scaled)}, 1);
  const torch::Tensor embedded =
      w.embeddings.index_select(0, ids.reshape({-1})).reshape({batch_size, length, kTokenDim}) *
      mask_f;
  // The graph adds the scattered embedding to (embedding + timing signal): 2x + t on tokens,
  // 0 on padding.
  torch::Tensor hidden = (embedded + (embedded + signal.unsqueeze(0))) * mask_f;  // [B, L, 256]

  // Padding keys get -1e9 on their logits; padding queries compute values nobody reads.
  const torch::Tensor key_bias =
      ((1.0f - mask.to(torch::kFloat32)) * kMaskBias).unsqueeze(1).unsqueeze(1);  // [B,1,1,L]
  for (int l = 0; l < 2; ++l) {
    const Weights::Layer& layer = w.layers[l];
    const int64_t width = layer.qkv_weight.size(0);
    const int64_t head_dim = width / kHeads;
    const torch::Tensor normed =
        LayerNorm(hidden, layer.attention_norm_scale, layer.attention_norm_bias);
    const torch::Tensor qkv = torch::matmul(normed, layer.qkv_weight) + layer.qkv_bias;
    auto split = [&](int part) {  // [B, L, width] -> [B, heads, L, head_dim]
      return qkv.narrow(-1, part * width, width)
          .reshape({batch_size, length, kHeads, head_dim})
          .permute({0, 2, 1, 3});
    };
    const torch::Tensor query = split(0) * (1.0f / std::sqrt(static_cast<float>(head_dim)));
    const torch::Tensor key = split(1);
    const torch::Tensor value = split(2);
    const torch::Tensor logits = torch::matmul(query, key.transpose(-1, -2)) + key_bias;
    const torch::Tensor attended = torch::matmul(torch::softmax(logits, -1), value)
                                       .permute({0, 2, 1, 3})
                                       .reshape({batch_size, length, width});
    const torch::Tensor attention =
        torch::matmul(attended, layer.output_weight) + layer.output_bias;  // [B, L, 512]
    const torch::Tensor residual =
        l == 0 ? (torch::matmul(hidden, layer.residual_weight) + layer.residual_bias) * mask_f
               : hidden;
    hidden = attention + residual;
    const torch::Tensor ffn_input = LayerNorm(hidden, layer.ffn_norm_scale, layer.ffn_norm_bias);
    const torch::Tensor ffn =
        torch::matmul(
            torch::relu(torch::matmul(ffn_input, layer.ffn_in_weight) + layer.ffn_in_bias),
            layer.ffn_out_weight) +
        layer.ffn_out_bias;
    hidden = hidden + ffn * mask_f;
  }
  const torch::Tensor counts = lengths.clamp_min(1).to(torch::kFloat32).unsqueeze(1);  // [B, 1]
  const torch::Tensor pooled = (hidden * mask_f).sum(1) / counts;                      // [B, 512]
  const torch::Tensor projected =
      torch::tanh(torch::matmul(pooled, w.pooled_weight) + w.pooled_bias);
  const torch::Tensor normalized =
      projected * torch::rsqrt(projected.square().sum(-1, true).clamp_min(kL2Epsilon));
  const torch::Tensor contiguous = normalized.contiguous();
  return std::vector<float>(contiguous.data_ptr<float>(),
                            contiguous.data_ptr<float>() + contiguous.numel());
}

}  // namespace anyrig::text
