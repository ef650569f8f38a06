// The generator library on its own (no data): config, masking schedule, guidance, top-k,
// decoding, padding, and the model file.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "generator/config.h"
#include "generator/model.h"
#include "generator/network.h"
#include "generator/sampling.h"
#include "tests/tokenizer/tokenizer_test_util.h"
#include "tokenizer/hdf5_io.h"

namespace anyrig::generator {
namespace {

using testing_support::RigShape;
using testing_support::SourceFile;
using testing_support::SyntheticRigTensors;
using testing_support::SyntheticSkeleton;

GeneratorConfig Tiny() {
  auto c = LoadGeneratorConfig(SourceFile("configs/generator/tiny.yaml"));
  EXPECT_TRUE(c.ok()) << c.status().message();
  return *c;
}

TokenVocabulary SmallVocabulary() {
  TokenVocabulary v;
  v.layers = 3;
  v.codebook_size = 16;
  v.tokenizer_hash = "0123456789abcdef";
  return v;
}

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("anyrig_gen_" + std::to_string(getpid()) + "_" + name))
      .string();
}

// Inputs the config fuzzer (tests/fuzz/config_fuzz.cc) once crashed the shared YAML field
// reader with: clear errors here too.
TEST(GeneratorConfigTest, FuzzFindingsAreClearErrors) {
  int seen = 0;
  for (const auto& e : std::filesystem::directory_iterator(SourceFile("tests/fuzz/regressions/config"))) {
    auto c = ParseGeneratorConfig(testing_support::ReadText(e.path().string()), "finding.yaml");
    ASSERT_FALSE(c.ok()) << e.path();
    EXPECT_NE(c.status().message().find("finding.yaml"), std::string::npos) << c.status().message();
    ++seen;
  }
  EXPECT_GT(seen, 0);
}

TEST(GeneratorConfigTest, ShippedConfigsLoadAndReadBackTheSame) {
  for (const char* name : {"tiny", "small"}) {
    auto c = LoadGeneratorConfig(SourceFile(std::string("configs/generator/") + name + ".yaml"));
    ASSERT_TRUE(c.ok()) << c.status().message();
    auto back = ParseGeneratorConfig(GeneratorConfigToYaml(*c), "printed");
    ASSERT_TRUE(back.ok()) << back.status().message();
    EXPECT_EQ(GeneratorConfigToYaml(*back), GeneratorConfigToYaml(*c));
  }
}

TEST(GeneratorConfigTest, ErrorsNameTheKey) {
  auto unknown = ParseGeneratorConfig("model:\n  widht: 64\n", "c.yaml");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("c.yaml:2: model.widht: unknown key"), std::string::npos)
      << unknown.status().message();
  auto heads = ParseGeneratorConfig("model:\n  width: 64\n  heads: 5\n", "c.yaml");
  ASSERT_FALSE(heads.ok());
  EXPECT_NE(heads.status().message().find("model.heads"), std::string::npos);
  auto type = ParseGeneratorConfig("sample:\n  cfg: strong\n", "c.yaml");
  ASSERT_FALSE(type.ok());
  EXPECT_NE(type.status().message().find("sample.cfg"), std::string::npos);
  auto crop = ParseGeneratorConfig("train:\n  crop_tokens: 1\n", "c.yaml");
  EXPECT_FALSE(crop.ok());
}

TEST(MaskScheduleTest, CosineFromAllMaskedToNone) {
  EXPECT_DOUBLE_EQ(CosineMaskRatio(0), 1.0);
  EXPECT_NEAR(CosineMaskRatio(1), 0.0, 1e-12);
  EXPECT_NEAR(CosineMaskRatio(0.5), std::cos(M_PI / 4), 1e-12);
  for (double r = 0; r < 1; r += 0.05) EXPECT_GT(CosineMaskRatio(r), CosineMaskRatio(r + 0.05));
  EXPECT_EQ(MaskedCount(20, 0), 20);
  EXPECT_EQ(MaskedCount(20, 1), 1);  // never nothing to learn from
  EXPECT_EQ(MaskedCount(1, 0.3), 1);
  for (int n : {2, 7, 64}) {
    for (double r = 0; r <= 1; r += 0.1) {
      EXPECT_GE(MaskedCount(n, r), 1);
      EXPECT_LE(MaskedCount(n, r), n);
    }
  }
}

TEST(GuidanceTest, ScaleOneIsConditionalZeroIsUnconditional) {
  const torch::Tensor cond = torch::tensor({1.0f, 3.0f}), uncond = torch::tensor({0.0f, 1.0f});
  EXPECT_TRUE(torch::allclose(Guide(cond, uncond, 1.0), cond));
  EXPECT_TRUE(torch::allclose(Guide(cond, uncond, 0.0), uncond));
  EXPECT_TRUE(torch::allclose(Guide(cond, uncond, 3.0), torch::tensor({3.0f, 7.0f})));
}

TEST(TopKFilterTest, KeepsTheMostLikelyFraction) {
  const torch::Tensor logits = torch::arange(10, torch::kFloat).view({1, 10});
  const torch::Tensor kept = TopKFilter(logits, 0.7);  // ceil(0.3 * 10) = 3
  EXPECT_EQ(torch::isfinite(kept).sum().item<int64_t>(), 3);
  EXPECT_TRUE(torch::isfinite(kept[0][9]).item<bool>());
  EXPECT_FALSE(torch::isfinite(kept[0][6]).item<bool>());
  EXPECT_TRUE(torch::equal(TopKFilter(logits, 0), logits));
}

class SamplingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::manual_seed(3);
    network_ = GeneratorNetwork(Tiny().model, 3, 16);
    rig_ = SyntheticRigTensors(SyntheticSkeleton(9, RigShape::kTree), 512);
    text_ = torch::randn({512});
  }
  GeneratorNetwork network_{nullptr};
  tokenizer::RigTensors rig_;
  torch::Tensor text_;
};

TEST_F(SamplingTest, DecodingGivesValidIdsOfEveryLayer) {
  SampleOptions o;
  o.steps = 4;
  for (int length : {1, 5, 23}) {
    const torch::Tensor t = SampleTokens(network_, text_, rig_, length, o);
    ASSERT_EQ(t.sizes(), (std::vector<int64_t>{length, 3}));
    EXPECT_EQ(t.scalar_type(), torch::kInt);
    EXPECT_GE(t.min().item<int>(), 0);
    EXPECT_LT(t.max().item<int>(), 16);  // never the mask or pad id
  }
}

TEST_F(SamplingTest, TheSeedDecidesTheTokens) {
  SampleOptions o;
  o.seed = 5;
  const torch::Tensor a = SampleTokens(network_, text_, rig_, 30, o);
  const torch::Tensor b = SampleTokens(network_, text_, rig_, 30, o);
  EXPECT_TRUE(torch::equal(a, b));
  o.seed = 6;
  EXPECT_FALSE(torch::equal(a, SampleTokens(network_, text_, rig_, 30, o)));
  const int l1 = SampleLength(network_, text_, rig_, 9, 2, 50);
  EXPECT_EQ(l1, SampleLength(network_, text_, rig_, 9, 2, 50));
  for (uint64_t seed = 0; seed < 20; ++seed) {
    const int l = SampleLength(network_, text_, rig_, seed, 4, 12);
    EXPECT_GE(l, 4);
    EXPECT_LE(l, 12);
  }
}

TEST_F(SamplingTest, PaddingDoesNotChangeTheRealPositions) {
  network_->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor ids = torch::randint(0, 16, {1, 6}, torch::kLong);
  const torch::Tensor text = network_->TextToken(text_.view({1, -1}), torch::tensor({false}));
  const torch::Tensor rig = network_->RigToken(rig_).unsqueeze(0);
  const torch::Tensor alone = network_->MaskedLogits(ids, text, rig, torch::zeros({1, 6}, torch::kBool));
  const torch::Tensor padded_ids = torch::cat({ids, torch::full({1, 4}, network_->pad_id(), torch::kLong)}, 1);
  const torch::Tensor pad = torch::cat({torch::zeros({1, 6}, torch::kBool), torch::ones({1, 4}, torch::kBool)}, 1);
  const torch::Tensor padded = network_->MaskedLogits(padded_ids, text, rig, pad).narrow(1, 0, 6);
  EXPECT_TRUE(torch::allclose(alone, padded, 1e-4, 1e-5));
  const torch::Tensor tokens = torch::randint(0, 16, {1, 6, 3}, torch::kLong);
  const torch::Tensor q = torch::tensor({2}, torch::kLong);
  const torch::Tensor r1 = network_->ResidualLogits(tokens, q, text, rig, torch::zeros({1, 6}, torch::kBool));
  const torch::Tensor r2 = network_->ResidualLogits(
      torch::cat({tokens, torch::zeros({1, 4, 3}, torch::kLong)}, 1), q, text, rig, pad).narrow(1, 0, 6);
  EXPECT_TRUE(torch::allclose(r1, r2, 1e-4, 1e-5));
}

TEST_F(SamplingTest, TheResidualLayerSeesOnlyTheLayersBelow) {
  network_->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor text = network_->TextToken(text_.view({1, -1}), torch::tensor({false}));
  const torch::Tensor rig = network_->RigToken(rig_).unsqueeze(0);
  torch::Tensor tokens = torch::randint(0, 16, {1, 5, 3}, torch::kLong);
  const torch::Tensor q = torch::tensor({1}, torch::kLong);
  const torch::Tensor before = network_->ResidualLogits(tokens, q, text, rig, torch::Tensor());
  tokens.select(2, 2).random_(0, 16);  // layer 2 is above q = 1: no effect
  tokens.select(2, 1).random_(0, 16);  // layer 1 is the one predicted: no effect either
  EXPECT_TRUE(torch::allclose(before, network_->ResidualLogits(tokens, q, text, rig, torch::Tensor())));
  tokens.select(2, 0).random_(0, 16);
  EXPECT_FALSE(torch::allclose(before, network_->ResidualLogits(tokens, q, text, rig, torch::Tensor())));
}

TEST(GeneratorModelTest, SavesAndLoadsExactlyAndHalf) {
  GeneratorModel model(Tiny(), SmallVocabulary(), 4);
  const std::string path = TempPath("model.h5"), half = TempPath("half.h5");
  ASSERT_TRUE(SaveGeneratorModel(path, model).ok());
  ASSERT_TRUE(SaveGeneratorModel(half, model, nullptr, true).ok());
  auto loaded = LoadGeneratorModel(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  EXPECT_EQ((*loaded)->vocabulary().tokenizer_hash, "0123456789abcdef");
  EXPECT_EQ((*loaded)->vocabulary().codebook_size, 16);
  auto a = model.network->named_parameters(), b = (*loaded)->network->named_parameters();
  for (const auto& p : a) EXPECT_TRUE(torch::equal(p.value(), b[p.key()])) << p.key();
  auto h = LoadGeneratorModel(half);
  ASSERT_TRUE(h.ok()) << h.status().message();
  EXPECT_LT(std::filesystem::file_size(half), std::filesystem::file_size(path));
  for (const auto& p : (*h)->network->named_parameters()) {
    EXPECT_TRUE(torch::allclose(p.value(), a[p.key()], 1e-3, 1e-3)) << p.key();
  }
  // a checkpoint needs a step; a model is not one
  tokenizer::TrainingState state;
  auto not_checkpoint = LoadGeneratorModel(path, &state);
  EXPECT_FALSE(not_checkpoint.ok());
  std::remove(path.c_str());
  std::remove(half.c_str());
}

TEST(GeneratorModelTest, ForeignAndMisShapedFilesAreClearErrors) {
  const std::string path = TempPath("foreign.h5");
  {
    auto w = tokenizer::Hdf5Writer::Create(path);
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->WriteString("", "format", "anyrig-tokenizer").ok());
    ASSERT_TRUE((*w)->Commit().ok());
  }
  auto foreign = LoadGeneratorModel(path);
  ASSERT_FALSE(foreign.ok());
  EXPECT_NE(foreign.status().message().find("not an anyrig generator"), std::string::npos);
  // the tiny config's text over the tensors of a narrower network: shapes disagree
  GeneratorConfig other = Tiny();
  other.model.width = 16;
  GeneratorModel narrow(other, SmallVocabulary(), 1);
  {
    auto w = tokenizer::Hdf5Writer::Create(path);
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->WriteString("", "format", "anyrig-generator").ok());
    ASSERT_TRUE((*w)->WriteInt("", "format_version", kGeneratorFormatVersion).ok());
    ASSERT_TRUE((*w)->WriteString("", "config", GeneratorConfigToYaml(Tiny())).ok());
    ASSERT_TRUE((*w)->WriteInt("", "token_layers", 3).ok());
    ASSERT_TRUE((*w)->WriteInt("", "codebook_size", 16).ok());
    ASSERT_TRUE((*w)->WriteInt("", "downsample", 4).ok());
    ASSERT_TRUE((*w)->WriteDouble("", "fps", 20).ok());
    ASSERT_TRUE((*w)->WriteString("", "tokenizer_hash", "x").ok());
    for (const auto& p : narrow.network->named_parameters()) {
      std::string name = p.key();
      for (char& c : name) {
        if (c == '.') c = '/';
      }
      ASSERT_TRUE((*w)->WriteTensor("network/" + name, p.value().detach()).ok());
    }
    ASSERT_TRUE((*w)->Commit().ok());
  }
  auto misshaped = LoadGeneratorModel(path);
  ASSERT_FALSE(misshaped.ok());
  EXPECT_NE(misshaped.status().message().find("has shape"), std::string::npos)
      << misshaped.status().message();
  EXPECT_NE(misshaped.status().message().find(path), std::string::npos);
  auto missing = LoadGeneratorModel(TempPath("does_not_exist.h5"));
  EXPECT_FALSE(missing.ok());
  std::remove(path.c_str());
}

}  // namespace
}  // namespace anyrig::generator
