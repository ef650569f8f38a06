#include "generator/network.h"

#include <cmath>

namespace anyrig::generator {

namespace F = torch::nn::functional;

TransformerStackImpl::TransformerStackImpl(int width, int heads, int blocks, int ff_mult,
                                           double dropout)
    : heads_(heads), dropout_(dropout) {
  for (int b = 0; b < blocks; ++b) {
    Block k;
    const std::string p = "block" + std::to_string(b) + "_";
    k.norm1 = register_module(p + "norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({width})));
    k.norm2 = register_module(p + "norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({width})));
    k.qkv = register_module(p + "qkv", torch::nn::Linear(width, 3 * width));
    k.out = register_module(p + "out", torch::nn::Linear(width, width));
    k.ff1 = register_module(p + "ff1", torch::nn::Linear(width, width * ff_mult));
    k.ff2 = register_module(p + "ff2", torch::nn::Linear(width * ff_mult, width));
    blocks_.push_back(k);
  }
}

torch::Tensor TransformerStackImpl::forward(torch::Tensor x, const torch::Tensor& pad) {
  const int64_t B = x.size(0), S = x.size(1), W = x.size(2), H = heads_, D = W / H;
  // additive key mask [B, 1, 1, S]: padding never receives attention
  torch::Tensor key_mask;
  if (pad.defined()) {
    key_mask = torch::zeros({B, 1, 1, S}).masked_fill(pad.view({B, 1, 1, S}), -1e9);
  }
  const double scale = 1.0 / std::sqrt(static_cast<double>(D));
  for (Block& k : blocks_) {
    auto qkv = k.qkv(k.norm1(x)).view({B, S, 3, H, D}).permute({2, 0, 3, 1, 4});  // [3,B,H,S,D]
    auto parts = qkv.unbind(0);
    torch::Tensor att = torch::matmul(parts[0], parts[1].transpose(-1, -2)) * scale;
    if (key_mask.defined()) att = att + key_mask;
    att = F::dropout(torch::softmax(att, -1), F::DropoutFuncOptions().p(dropout_).training(is_training()));
    torch::Tensor y = torch::matmul(att, parts[2]).transpose(1, 2).reshape({B, S, W});
    x = x + F::dropout(k.out(y), F::DropoutFuncOptions().p(dropout_).training(is_training()));
    torch::Tensor h = k.ff2(F::gelu(k.ff1(k.norm2(x))));
    x = x + F::dropout(h, F::DropoutFuncOptions().p(dropout_).training(is_training()));
  }
  return x;
}

GeneratorNetworkImpl::GeneratorNetworkImpl(const GeneratorNetworkConfig& c, int layers,
                                           int codebook_size)
    : config_(c), layers_(layers), codebook_size_(codebook_size) {
  const int W = c.width, K = codebook_size, Q = layers;
  text_proj_ = register_module("text_proj", torch::nn::Linear(c.text_dim, W));
  null_text_ = register_parameter("null_text", torch::randn({W}) * 0.02);
  rig_joint_ = register_module(
      "rig_joint", torch::nn::Sequential(torch::nn::Linear(c.text_dim + 6, c.rig_width),
                                         torch::nn::GELU(),
                                         torch::nn::Linear(c.rig_width, c.rig_width)));
  rig_out_ = register_module("rig_out", torch::nn::Linear(2 * c.rig_width, W));
  token_embedding_ = register_module("token_embedding", torch::nn::Embedding(K + 2, W));
  masked_ = register_module("masked", TransformerStack(W, c.heads, c.layers, c.ff_mult, c.dropout));
  masked_norm_ = register_module("masked_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({W})));
  masked_head_ = register_module("masked_head", torch::nn::Linear(W, K));
  layer_embedding_ = register_module("layer_embedding", torch::nn::Embedding(Q * K, W));
  layer_query_ = register_module("layer_query", torch::nn::Embedding(Q, W));
  residual_ = register_module(
      "residual", TransformerStack(W, c.heads, c.residual_layers, c.ff_mult, c.dropout));
  residual_norm_ = register_module("residual_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({W})));
  residual_head_weight_ =
      register_parameter("residual_head_weight", torch::randn({Q, K, W}) / std::sqrt(W));
  residual_head_bias_ = register_parameter("residual_head_bias", torch::zeros({Q, K}));
  length_head_ = register_module(
      "length_head", torch::nn::Sequential(torch::nn::Linear(2 * W, W), torch::nn::GELU(),
                                           torch::nn::Linear(W, c.max_tokens)));
  for (auto* e : {&token_embedding_, &layer_embedding_, &layer_query_}) {
    torch::NoGradGuard no_grad;
    (*e)->weight.normal_(0, 0.02);
  }
}

torch::Tensor GeneratorNetworkImpl::Positions(int64_t length) const {
  const int W = config_.width;
  torch::Tensor pos = torch::arange(length, torch::kFloat).unsqueeze(1);
  torch::Tensor freq = torch::exp(torch::arange(0, W, 2, torch::kFloat) * (-std::log(10000.0) / W));
  torch::Tensor out = torch::zeros({length, W});
  out.index_put_({torch::indexing::Slice(), torch::indexing::Slice(0, W, 2)}, torch::sin(pos * freq));
  out.index_put_({torch::indexing::Slice(), torch::indexing::Slice(1, W, 2)}, torch::cos(pos * freq));
  return out;
}

torch::Tensor GeneratorNetworkImpl::RigToken(const tokenizer::RigTensors& rig) {
  torch::Tensor joint = rig_joint_->forward(torch::cat({rig.text, rig.static_input}, 1));  // [J, R]
  torch::Tensor pooled = torch::cat({joint.mean(0), std::get<0>(joint.max(0))});
  return rig_out_(pooled);
}

torch::Tensor GeneratorNetworkImpl::TextToken(const torch::Tensor& text, const torch::Tensor& dropped) {
  torch::Tensor t = text_proj_(text);
  return torch::where(dropped.unsqueeze(1), null_text_.expand_as(t), t);
}

namespace {
// [B, P + S, W] with P prefix tokens, the padding mask extended over them (never padded).
torch::Tensor PrefixPad(const torch::Tensor& pad, int64_t prefix) {
  if (!pad.defined()) return pad;
  return torch::cat({torch::zeros({pad.size(0), prefix}, torch::kBool), pad}, 1);
}
}  // namespace

torch::Tensor GeneratorNetworkImpl::MaskedLogits(const torch::Tensor& ids,
                                                 const torch::Tensor& text_tok,
                                                 const torch::Tensor& rig_tok,
                                                 const torch::Tensor& pad) {
  const int64_t S = ids.size(1);
  torch::Tensor x = token_embedding_(ids) + Positions(S).unsqueeze(0);
  x = torch::cat({text_tok.unsqueeze(1), rig_tok.unsqueeze(1), x}, 1);
  x = masked_(x, PrefixPad(pad, 2)).narrow(1, 2, S);
  return masked_head_(masked_norm_(x));
}

torch::Tensor GeneratorNetworkImpl::ResidualLogits(const torch::Tensor& tokens,
                                                   const torch::Tensor& q,
                                                   const torch::Tensor& text_tok,
                                                   const torch::Tensor& rig_tok,
                                                   const torch::Tensor& pad) {
  const int64_t B = tokens.size(0), S = tokens.size(1), Q = layers_, K = codebook_size_;
  // embeddings of every layer's code, summed over the layers below q
  torch::Tensor offsets = torch::arange(Q, torch::kLong) * K;                    // [Q]
  torch::Tensor emb = layer_embedding_(tokens.to(torch::kLong).clamp(0, K - 1) + offsets);  // [B,S,Q,W]
  torch::Tensor below = (torch::arange(Q, torch::kLong).unsqueeze(0) < q.unsqueeze(1))
                            .to(torch::kFloat).view({B, 1, Q, 1});
  torch::Tensor x = (emb * below).sum(2) + Positions(S).unsqueeze(0);
  x = torch::cat({text_tok.unsqueeze(1), rig_tok.unsqueeze(1), layer_query_(q).unsqueeze(1), x}, 1);
  x = residual_norm_(residual_(x, PrefixPad(pad, 3)).narrow(1, 3, S));     // [B, S, W]
  torch::Tensor w = residual_head_weight_.index_select(0, q);               // [B, K, W]
  torch::Tensor b = residual_head_bias_.index_select(0, q).unsqueeze(1);    // [B, 1, K]
  return torch::bmm(x, w.transpose(1, 2)) + b;
}

torch::Tensor GeneratorNetworkImpl::LengthLogits(const torch::Tensor& text_tok,
                                                 const torch::Tensor& rig_tok) {
  return length_head_->forward(torch::cat({text_tok, rig_tok}, 1));
}

}  // namespace anyrig::generator
