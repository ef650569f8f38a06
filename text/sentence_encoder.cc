#include "text/sentence_encoder.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "text/sentencepiece_tokenizer.h"
#include "text/use_lite.h"
#include "text/weight_file.h"

namespace anyrig::text {

std::string DefaultWeightsPath() {
  if (const char* env = std::getenv("ANYRIG_TEXT_ENCODER"); env != nullptr && *env != '\0') {
    return env;
  }
  return std::string(ANYRIG_SOURCE_DIR) + "/third_party/npm/use-lite/use_lite.h5";
}

SentenceEncoder::SentenceEncoder(std::unique_ptr<SentencePieceTokenizer> tokenizer,
                                 std::unique_ptr<UseLite> net, SentenceEncoderOptions options)
    : tokenizer_(std::move(tokenizer)), network_(std::move(net)), options_(options) {}

SentenceEncoder::~SentenceEncoder() = default;

Result<std::unique_ptr<SentenceEncoder>> SentenceEncoder::Load(const std::string& weights_path,
                                                               SentenceEncoderOptions options) {
  if (options.batch_size < 1) return Status::Error("batch_size must be at least 1");
  auto file = ReadWeightFile(weights_path, kUseLiteFormatVersion, UseLiteTensorShapes());
  if (!file.ok()) {
    return file.status().WithPrefix("text encoder (made by scripts/prepare-text-encoder.sh)");
  }
  auto module = SpmModule::Get();
  if (!module.ok()) return module.status();
  auto tokenizer = SentencePieceTokenizer::Load(**module, file->tokenizer_model);
  if (!tokenizer.ok()) return tokenizer.status().WithPrefix(weights_path);
  auto network = std::make_unique<UseLite>(file->arrays);
  return std::unique_ptr<SentenceEncoder>(
      new SentenceEncoder(std::make_unique<SentencePieceTokenizer>(std::move(*tokenizer)),
                          std::move(network), options));
}

Result<std::vector<int>> SentenceEncoder::Tokenize(std::string_view text) const {
  return tokenizer_->Encode(text);
}

Result<std::vector<float>> SentenceEncoder::EmbedUncached(
    const std::vector<std::string>& sentences) const {
  std::vector<std::vector<int>> ids;
  ids.reserve(sentences.size());
  for (size_t i = 0; i < sentences.size(); ++i) {
    auto encoded = tokenizer_->Encode(sentences[i]);
    if (!encoded.ok()) return encoded.status().WithPrefix("sentence " + std::to_string(i + 1));
    ids.push_back(std::move(*encoded));
  }
  // Batches of similar length waste little work on padding; results do not depend on it.
  std::vector<size_t> order(ids.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return ids[a].size() < ids[b].size(); });
  std::vector<float> out(sentences.size() * kDim);
  for (size_t start = 0; start < order.size(); start += options_.batch_size) {
    const size_t end = std::min(order.size(), start + options_.batch_size);
    std::vector<std::vector<int>> batch;
    for (size_t k = start; k < end; ++k) batch.push_back(std::move(ids[order[k]]));
    const std::vector<float> embedded = network_->Forward(batch);
    for (size_t k = start; k < end; ++k) {
      std::copy(embedded.begin() + (k - start) * kDim, embedded.begin() + (k - start + 1) * kDim,
                out.begin() + order[k] * kDim);
    }
  }
  return out;
}

Result<std::vector<float>> SentenceEncoder::Embed(const std::vector<std::string>& sentences) {
  std::vector<float> out(sentences.size() * kDim);
  std::vector<std::string> missing;                           // distinct texts not in the cache
  std::unordered_map<std::string, std::vector<size_t>> rows;  // missing text -> its rows in out
  {
    std::lock_guard<std::mutex> lock(cache_mutex_);
    for (size_t i = 0; i < sentences.size(); ++i) {
      if (auto it = cache_.find(sentences[i]); it != cache_.end()) {
        std::copy(it->second.begin(), it->second.end(), out.begin() + i * kDim);
        ++cache_hits_;
        continue;
      }
      auto& slots = rows[sentences[i]];
      if (slots.empty()) {
        missing.push_back(sentences[i]);
        ++cache_misses_;
      } else {
        ++cache_hits_;
      }
      slots.push_back(i);
    }
  }
  if (missing.empty()) return out;
  auto computed = EmbedUncached(missing);
  if (!computed.ok()) return computed.status();
  std::lock_guard<std::mutex> lock(cache_mutex_);
  for (size_t m = 0; m < missing.size(); ++m) {
    const float* row = computed->data() + m * kDim;
    for (size_t i : rows[missing[m]]) std::copy(row, row + kDim, out.begin() + i * kDim);
    if (options_.cache_capacity > 0) {
      if (cache_.size() >= options_.cache_capacity) cache_.clear();
      cache_.emplace(missing[m], std::vector<float>(row, row + kDim));
    }
  }
  return out;
}

size_t SentenceEncoder::cache_size() const {
  std::lock_guard<std::mutex> lock(cache_mutex_);
  return cache_.size();
}

size_t SentenceEncoder::cache_hits() const {
  std::lock_guard<std::mutex> lock(cache_mutex_);
  return cache_hits_;
}

size_t SentenceEncoder::cache_misses() const {
  std::lock_guard<std::mutex> lock(cache_mutex_);
  return cache_misses_;
}

void SetTorchThreads(int threads) { at::set_num_threads(threads); }

double Cosine(const float* a, const float* b, int dim) {
  double dot = 0, aa = 0, bb = 0;
  for (int i = 0; i < dim; ++i) {
    dot += static_cast<double>(a[i]) * b[i];
    aa += static_cast<double>(a[i]) * a[i];
    bb += static_cast<double>(b[i]) * b[i];
  }
  return aa > 0 && bb > 0 ? dot / std::sqrt(aa * bb) : 0.0;
}

}  // namespace anyrig::text
