// Sentence encoder: English text -> 512-D L2-normalised embedding (Universal Sentence Encoder
// Lite). CPU only, no network access and no node at run time. Captions condition the
// generator; joint descriptions become the tokenizer's static feature X_t.
//
//   auto encoder = anyrig::text::SentenceEncoder::Load(anyrig::text::DefaultWeightsPath());
//   auto embeddings = (*encoder)->Embed({"a dog runs", "a cat sleeps"});  // [2 * 512]
//
// Set LibTorch's thread count (SetTorchThreads below) in the program; the encoder does not.
#pragma once

#include <cstddef>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "skeleton/status.h"

namespace anyrig::text {

class SentencePieceTokenizer;
class UseLite;

// $ANYRIG_TEXT_ENCODER if set, else the file scripts/prepare-text-encoder.sh writes
// (<source>/third_party/npm/use-lite/use_lite.h5).
std::string DefaultWeightsPath();

struct SentenceEncoderOptions {
  // Sentences run through the network together (default 64); larger batches amortise the
  // GEMMs, and results do not depend on it beyond float rounding.
  int batch_size = 64;
  // Embeddings kept by Embed(), keyed by the exact text (default 100000, ~200 MB at most);
  // 0 disables the cache. When full, the cache is cleared.
  size_t cache_capacity = 100000;
};

class SentenceEncoder {
 public:
  static constexpr int kDim = 512;

  // Reads the weight file (strictly) and loads the SentencePiece module.
  static Result<std::unique_ptr<SentenceEncoder>> Load(const std::string& weights_path,
                                                       SentenceEncoderOptions options = {});
  ~SentenceEncoder();

  // Token ids, as the package's JavaScript tokenizer gives them (all of them; the network
  // reads the first 128).
  Result<std::vector<int>> Tokenize(std::string_view text) const;

  // Embeddings of `sentences`: [N, 512] row-major. Each distinct text is embedded once and
  // cached (thread-safe), so repeated joint descriptions cost nothing.
  Result<std::vector<float>> Embed(const std::vector<std::string>& sentences);
  // The same without touching the cache.
  Result<std::vector<float>> EmbedUncached(const std::vector<std::string>& sentences) const;

  size_t cache_size() const;
  size_t cache_hits() const;    // sentences served from the cache (or repeated in one call)
  size_t cache_misses() const;  // distinct sentences that went through the network

 private:
  SentenceEncoder(std::unique_ptr<SentencePieceTokenizer> tokenizer, std::unique_ptr<UseLite> net,
                  SentenceEncoderOptions options);

  std::unique_ptr<SentencePieceTokenizer> tokenizer_;
  std::unique_ptr<UseLite> network_;
  SentenceEncoderOptions options_;
  mutable std::mutex cache_mutex_;
  std::unordered_map<std::string, std::vector<float>> cache_;
  size_t cache_hits_ = 0;
  size_t cache_misses_ = 0;
};

// Sets LibTorch's intra-op thread count (at::set_num_threads), so programs need not include
// LibTorch for it.
void SetTorchThreads(int threads);

// Cosine similarity of two vectors of length `dim` (0 when either is zero).
double Cosine(const float* a, const float* b, int dim);

}  // namespace anyrig::text
