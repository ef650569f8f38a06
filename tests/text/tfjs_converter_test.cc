// Reading TF.js weight manifests and vocab.json, and refusing graphs the network does not
// reproduce. (The real package is converted by scripts/prepare-text-encoder.sh; the parity test
// checks the result.)
#include "text/tfjs_converter.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>

namespace anyrig::text {
namespace {

namespace fs = std::filesystem;

class TfjsConverterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("anyrig_tfjs_test_" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& content) {
    std::ofstream((dir_ / name).string(), std::ios::binary) << content;
    return (dir_ / name).string();
  }
  // A shard holding float32 {1.5, -2} then int32 {7}.
  std::string Shard() {
    std::string bytes(12, '\0');
    const float f[2] = {1.5f, -2.0f};
    const int32_t i = 7;
    std::memcpy(bytes.data(), f, 8);
    std::memcpy(bytes.data() + 8, &i, 4);
    return bytes;
  }
  fs::path dir_;
};

constexpr char kManifest[] = R"({"modelTopology": {"node": [{"name": "x", "op": "Const"}]},
 "weightsManifest": [{"paths": ["shard1"], "weights": [
   {"name": "w", "shape": [2], "dtype": "float32"},
   {"name": "n", "shape": [], "dtype": "int32"}]}]})";

TEST_F(TfjsConverterTest, ReadsWeightsInManifestOrder) {
  Write("shard1", Shard());
  auto weights = ReadTfjsWeights(Write("model.json", kManifest));
  ASSERT_TRUE(weights.ok()) << weights.status().message();
  EXPECT_EQ(weights->at("w").values, (std::vector<float>{1.5f, -2.0f}));
  EXPECT_EQ(weights->at("w").shape, (std::vector<int64_t>{2}));
  EXPECT_EQ(weights->at("n").values, (std::vector<float>{7.0f}));
}

TEST_F(TfjsConverterTest, RejectsShortOrLongShards) {
  Write("shard1", Shard().substr(0, 10));
  auto short_shard = ReadTfjsWeights(Write("model.json", kManifest));
  ASSERT_FALSE(short_shard.ok());
  EXPECT_NE(short_shard.status().message().find("weight 'n'"), std::string::npos);
  Write("shard1", Shard() + "xxxx");
  EXPECT_FALSE(ReadTfjsWeights((dir_ / "model.json").string()).ok());
  fs::remove(dir_ / "shard1");
  EXPECT_FALSE(ReadTfjsWeights((dir_ / "model.json").string()).ok());
}

TEST_F(TfjsConverterTest, RejectsQuantizedWeights) {
  Write("shard1", Shard());
  std::string manifest = kManifest;
  manifest.replace(manifest.find("\"dtype\": \"float32\""), 18,
                   "\"dtype\": \"float32\", \"quantization\": {\"dtype\": \"uint8\"}");
  auto weights = ReadTfjsWeights(Write("model.json", manifest));
  ASSERT_FALSE(weights.ok());
  EXPECT_NE(weights.status().message().find("quantized"), std::string::npos);
}

TEST_F(TfjsConverterTest, ReadsVocabJsonWithNullScores) {
  auto vocab = ReadVocabJson(Write("vocab.json", R"([["a", -1.5], [":", null]])"));
  ASSERT_TRUE(vocab.ok());
  ASSERT_EQ(vocab->size(), 2u);
  EXPECT_EQ((*vocab)[0].piece, "a");
  EXPECT_FLOAT_EQ(*(*vocab)[0].score, -1.5f);
  EXPECT_FALSE((*vocab)[1].score.has_value());
  auto bad = ReadVocabJson(Write("bad.json", R"([["a", -1.5], ["b"]])"));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("entry 1"), std::string::npos);
  EXPECT_FALSE(ReadVocabJson(Write("broken.json", "[[")).ok());
}

TEST_F(TfjsConverterTest, RefusesAnotherGraph) {
  Write("shard1", Shard());
  Write("model.json", kManifest);
  Write("vocab.json", R"([["a", -1.5]])");
  const Status status = ConvertTfjsPackage(dir_.string(), (dir_ / "out.h5").string());
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("op 'Const'"), std::string::npos) << status.message();
  EXPECT_FALSE(fs::exists(dir_ / "out.h5"));
}

}  // namespace
}  // namespace anyrig::text
