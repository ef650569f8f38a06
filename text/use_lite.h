// Universal Sentence Encoder Lite, re-implemented in LibTorch from its TF.js graph: token
// embedding [8002, 256], sinusoidal timing signal, two pre-norm transformer layers (4 heads;
// widths 256 -> 512 and 512), masked mean pooling, a tanh layer and L2 normalisation.
// LibTorch stays inside use_lite.cc; this header is plain C++.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "skeleton/status.h"
#include "text/weight_file.h"

namespace anyrig::text {

// 2: the SentencePiece normaliser also composes a precomposed letter with a following mark;
// 3: and a compatibility expansion (U+2116 -> "No") with a following mark.
inline constexpr int kUseLiteFormatVersion = 3;
inline constexpr int kEmbeddingDim = 512;
// The graph keeps only the first 128 tokens of a sentence (ClipToMaxLength).
inline constexpr int kMaxTokens = 128;

// Name -> shape of every tensor in the weight file ([in, out] for every matrix).
const std::map<std::string, std::vector<int64_t>>& UseLiteTensorShapes();

class UseLite {
 public:
  // Takes the arrays of a weight file read against UseLiteTensorShapes().
  explicit UseLite(const std::map<std::string, FloatArray>& arrays);
  ~UseLite();
  UseLite(const UseLite&) = delete;
  UseLite& operator=(const UseLite&) = delete;

  // Embeddings of a batch of token-id sequences: [B, 512] row-major, each row L2-normalised.
  // Ids beyond kMaxTokens are dropped; an empty sequence embeds as the pooled zero vector, as
  // in the TF graph. Ids must lie in [0, 8002).
  std::vector<float> Forward(const std::vector<std::vector<int>>& batch) const;

 private:
  struct Weights;
  std::unique_ptr<Weights> weights_;
};

}  // namespace anyrig::text
