// The LibTorch network on its own: shapes, masking, truncation at 128 tokens, the empty case.
#include "text/use_lite.h"

#include <gtest/gtest.h>

#include <cmath>

#include "text/sentence_encoder.h"
#include "text/weight_file.h"

namespace anyrig::text {
namespace {

const UseLite& Network() {
  static std::unique_ptr<UseLite> network = [] {
    auto file = ReadWeightFile(DefaultWeightsPath(), kUseLiteFormatVersion, UseLiteTensorShapes());
    if (!file.ok()) {
      ADD_FAILURE() << file.status().message() << " (run scripts/prepare-text-encoder.sh)";
      return std::unique_ptr<UseLite>();
    }
    return std::make_unique<UseLite>(file->arrays);
  }();
  if (!network) throw std::runtime_error("no text encoder weights");
  return *network;
}

double Cos(const std::vector<float>& a, size_t row_a, const std::vector<float>& b, size_t row_b) {
  return Cosine(a.data() + row_a * kEmbeddingDim, b.data() + row_b * kEmbeddingDim, kEmbeddingDim);
}

TEST(UseLiteTest, PaddingDoesNotLeakIntoShortSentences) {
  const std::vector<int> short_ids = {11, 959, 2696};
  std::vector<int> long_ids;
  for (int i = 0; i < 40; ++i) long_ids.push_back(100 + i);
  const std::vector<float> alone = Network().Forward({short_ids});
  const std::vector<float> padded = Network().Forward({long_ids, short_ids});
  ASSERT_EQ(alone.size(), static_cast<size_t>(kEmbeddingDim));
  ASSERT_EQ(padded.size(), static_cast<size_t>(2 * kEmbeddingDim));
  EXPECT_GT(Cos(alone, 0, padded, 1), 0.999999);
  EXPECT_LT(Cos(padded, 0, padded, 1), 0.99);
}

TEST(UseLiteTest, KeepsOnlyTheFirst128Tokens) {
  std::vector<int> ids;
  for (int i = 0; i < 200; ++i) ids.push_back(6 + (i * 37) % 7000);
  const std::vector<int> head(ids.begin(), ids.begin() + kMaxTokens);
  const std::vector<float> out = Network().Forward({ids, head});
  EXPECT_GT(Cos(out, 0, out, 1), 0.999999);
  const std::vector<int> shorter(ids.begin(), ids.begin() + kMaxTokens - 1);
  EXPECT_LT(Cos(out, 0, Network().Forward({shorter}), 0), 0.999999);
}

TEST(UseLiteTest, EmptySentenceIsTheNormalisedPooledBias) {
  const std::vector<float> out = Network().Forward({{}, {11}});
  auto file = ReadWeightFile(DefaultWeightsPath(), kUseLiteFormatVersion, UseLiteTensorShapes());
  ASSERT_TRUE(file.ok());
  const std::vector<float>& bias = file->arrays.at("pooled/bias").values;
  std::vector<float> expected(kEmbeddingDim);
  double norm = 0;
  for (int i = 0; i < kEmbeddingDim; ++i) norm += std::pow(std::tanh(bias[i]), 2);
  for (int i = 0; i < kEmbeddingDim; ++i) expected[i] = std::tanh(bias[i]) / std::sqrt(norm);
  EXPECT_GT(Cos(out, 0, expected, 0), 0.999999);
  EXPECT_TRUE(Network().Forward({}).empty());
}

TEST(UseLiteTest, RejectsIdsOutsideTheTable) {
  EXPECT_THROW(Network().Forward({{8002}}), std::exception);
  EXPECT_THROW(Network().Forward({{-1}}), std::exception);
}

}  // namespace
}  // namespace anyrig::text
