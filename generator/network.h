// The generator's networks (DESIGN.md section 5, MoMask on SATA tokens), all in one module so
// one optimizer and one file hold them:
//   - a rig encoder: per-joint MLP over [X_t; X_g; X_l], mean- and max-pooled, so any rig gives
//     one vector and the same text can give a fox gait on a fox and a human gait on a human;
//   - the masked transformer over layer-0 tokens, prefixed by a text token and a rig token;
//   - the residual transformer: the sum of the embeddings of layers < q, prefixed by text, rig
//     and layer q, predicts layer q;
//   - the length estimator: [text; rig] -> a distribution over the number of tokens.
// A dropped text is replaced by a learned null token (classifier-free guidance).
#pragma once

#include <torch/torch.h>

#include "generator/config.h"
#include "tokenizer/rig_tensors.h"

namespace anyrig::generator {

// Pre-norm transformer blocks over [B, S, W]; `pad` [B, S] bool marks padding (ignored as keys).
class TransformerStackImpl : public torch::nn::Module {
 public:
  TransformerStackImpl(int width, int heads, int blocks, int ff_mult, double dropout);
  torch::Tensor forward(torch::Tensor x, const torch::Tensor& pad);

 private:
  struct Block {
    torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
    torch::nn::Linear qkv{nullptr}, out{nullptr}, ff1{nullptr}, ff2{nullptr};
  };
  std::vector<Block> blocks_;
  int heads_;
  double dropout_;
};
TORCH_MODULE(TransformerStack);

class GeneratorNetworkImpl : public torch::nn::Module {
 public:
  GeneratorNetworkImpl(const GeneratorNetworkConfig& config, int layers, int codebook_size);

  int mask_id() const { return codebook_size_; }      // layer-0 input: a masked position
  int pad_id() const { return codebook_size_ + 1; }   // layer-0 input: padding
  int layers() const { return layers_; }
  int codebook_size() const { return codebook_size_; }

  // [W] for one rig.
  torch::Tensor RigToken(const tokenizer::RigTensors& rig);
  // text [B, text_dim] -> [B, W]; rows where `dropped` [B] bool is true get the null token.
  torch::Tensor TextToken(const torch::Tensor& text, const torch::Tensor& dropped);

  // ids [B, S] in [0, K + 2) (mask, pad ids above); text_tok, rig_tok [B, W] -> [B, S, K].
  torch::Tensor MaskedLogits(const torch::Tensor& ids, const torch::Tensor& text_tok,
                             const torch::Tensor& rig_tok, const torch::Tensor& pad);
  // tokens [B, S, Q] (any id at padding), layer q [B] in [1, Q) -> logits of layer q [B, S, K].
  torch::Tensor ResidualLogits(const torch::Tensor& tokens, const torch::Tensor& q,
                               const torch::Tensor& text_tok, const torch::Tensor& rig_tok,
                               const torch::Tensor& pad);
  // [B, max_tokens]: class c is a sequence of c + 1 tokens.
  torch::Tensor LengthLogits(const torch::Tensor& text_tok, const torch::Tensor& rig_tok);

 private:
  torch::Tensor Positions(int64_t length) const;  // [S, W] sinusoidal

  GeneratorNetworkConfig config_;
  int layers_, codebook_size_;
  torch::nn::Linear text_proj_{nullptr};
  torch::Tensor null_text_;  // [W]
  torch::nn::Sequential rig_joint_{nullptr};
  torch::nn::Linear rig_out_{nullptr};
  torch::nn::Embedding token_embedding_{nullptr};     // K + 2 (mask, pad)
  TransformerStack masked_{nullptr};
  torch::nn::LayerNorm masked_norm_{nullptr};
  torch::nn::Linear masked_head_{nullptr};
  torch::nn::Embedding layer_embedding_{nullptr};     // Q * K codes of every layer
  torch::nn::Embedding layer_query_{nullptr};         // Q: which layer to predict
  TransformerStack residual_{nullptr};
  torch::nn::LayerNorm residual_norm_{nullptr};
  torch::Tensor residual_head_weight_, residual_head_bias_;  // [Q, K, W], [Q, K] (row 0 unused)
  torch::nn::Sequential length_head_{nullptr};
};
TORCH_MODULE(GeneratorNetwork);

}  // namespace anyrig::generator
