// The tokenizer config: the shipped YAML files, strict parsing (unknown keys and types name
// the file, the line and the dotted key), Validate() and the YAML text it prints back.
#include "tokenizer/config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "tests/tokenizer/tokenizer_test_util.h"

namespace anyrig::tokenizer {
namespace {

using testing_support::ScopedTempDir;
using testing_support::SourceFile;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// The message of parsing `yaml` as file "test.yaml", which must fail.
std::string ParseError(const std::string& yaml) {
  auto c = ParseTokenizerConfig(yaml, "test.yaml");
  EXPECT_FALSE(c.ok()) << "accepted:\n" << yaml;
  return c.ok() ? std::string() : c.status().message();
}

TEST(ConfigTest, ParsesTinySmallAndBase) {
  auto tiny = LoadTokenizerConfig(SourceFile("configs/tokenizer/tiny.yaml"));
  ASSERT_TRUE(tiny.ok()) << tiny.status().message();
  EXPECT_EQ(tiny->name, "tiny");
  EXPECT_EQ(tiny->model.width, 16);
  EXPECT_EQ(tiny->model.heads, 2);
  EXPECT_EQ(tiny->model.encoder_blocks, 1);
  EXPECT_EQ(tiny->model.decoder_blocks, 1);
  EXPECT_EQ(tiny->model.max_frames, 64);
  EXPECT_EQ(tiny->model.text_dim, 512);  // default
  EXPECT_TRUE(tiny->model.gnn && tiny->model.text && tiny->model.modulation);
  EXPECT_EQ(tiny->bottleneck.kind, "rvq");
  EXPECT_EQ(tiny->bottleneck.latent_dim, 16);
  EXPECT_EQ(tiny->bottleneck.layers, 6);
  EXPECT_EQ(tiny->bottleneck.codebook_size, 32);
  EXPECT_EQ(tiny->data.window, 16);
  EXPECT_EQ(tiny->data.overlap, 4);
  EXPECT_EQ(tiny->data.min_frames, 8);
  EXPECT_EQ(tiny->train.batch, 4);
  EXPECT_EQ(tiny->train.rigs_per_step, 2);
  EXPECT_DOUBLE_EQ(tiny->train.lr, 0.002);
  EXPECT_EQ(tiny->train.log_every, 1);
  EXPECT_DOUBLE_EQ(tiny->loss.position, LossConfig{}.position);  // untouched section

  auto small = LoadTokenizerConfig(SourceFile("configs/tokenizer/small.yaml"));
  ASSERT_TRUE(small.ok()) << small.status().message();
  EXPECT_EQ(small->name, "small");
  EXPECT_EQ(small->model.width, 64);
  EXPECT_EQ(small->bottleneck.codebook_size, 512);
  EXPECT_EQ(small->data.window, 64);
  EXPECT_EQ(small->train.warmup_steps, 200);
  EXPECT_DOUBLE_EQ(small->train.lr, 0.0005);

  auto base = LoadTokenizerConfig(SourceFile("configs/tokenizer/base.yaml"));
  ASSERT_TRUE(base.ok()) << base.status().message();
  EXPECT_EQ(base->name, "base");
  EXPECT_EQ(base->model.heads, 8);
  EXPECT_GT(base->model.width, small->model.width);
  EXPECT_EQ(base->model.width % base->model.heads, 0);
  EXPECT_EQ(base->model.encoder_blocks, 3);
  EXPECT_EQ(base->train.batch, 32);
  EXPECT_EQ(base->train.steps, 100000);
  EXPECT_DOUBLE_EQ(base->train.lr, 0.0002);
}

TEST(ConfigTest, DefaultsValidate) {
  EXPECT_TRUE(TokenizerConfig{}.Validate().ok()) << TokenizerConfig{}.Validate().message();
  auto empty = ParseTokenizerConfig("name: defaults\n", "d.yaml");
  ASSERT_TRUE(empty.ok()) << empty.status().message();
  auto back = ParseTokenizerConfig(TokenizerConfigToYaml(*empty), "round trip");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->name, "defaults");
  TokenizerConfig defaults;
  defaults.name = "defaults";
  EXPECT_EQ(TokenizerConfigToYaml(*back), TokenizerConfigToYaml(defaults));
}

TEST(ConfigTest, DeepNestingAndHugeLinesAreErrorsNamingTheFile) {
  const std::string deep = "model:\n  width: " + std::string(100000, '[') + std::string(100000, ']') + "\n";
  const std::string m = ParseError(deep);
  EXPECT_TRUE(Contains(m, "test.yaml: line 2")) << m;
  EXPECT_TRUE(Contains(m, "nested more than 500 levels deep")) << m;
  const std::string huge = ParseError("name: x\nmodel:\n  width: " + std::string(100 << 20, '9') + "\n");
  EXPECT_TRUE(Contains(huge, "model.width")) << huge.substr(0, 300);
  EXPECT_LT(huge.size(), 300u) << huge.substr(0, 300);
}

TEST(ConfigTest, UnknownKeysNameTheFileLineAndDottedPath) {
  const std::string m = ParseError("name: x\nmodel:\n  width: 16\n  widht: 16\n");
  EXPECT_TRUE(Contains(m, "test.yaml:4")) << m;
  EXPECT_TRUE(Contains(m, "model.widht")) << m;
  EXPECT_TRUE(Contains(m, "unknown key")) << m;

  const std::string top = ParseError("name: x\ntrian:\n  steps: 3\n");
  EXPECT_TRUE(Contains(top, "test.yaml:2")) << top;
  EXPECT_TRUE(Contains(top, "trian: unknown key")) << top;

  // A key that exists in another section is still unknown here.
  const std::string moved = ParseError("data:\n  lr: 0.1\n");
  EXPECT_TRUE(Contains(moved, "data.lr: unknown key")) << moved;

  // The file name is the one handed to LoadTokenizerConfig.
  ScopedTempDir dir;
  const std::string path = dir.File("typo.yaml");
  testing_support::WriteText(path, "bottleneck:\n  codebook_sise: 8\n");
  auto loaded = LoadTokenizerConfig(path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_TRUE(Contains(loaded.status().message(), path + ":2: bottleneck.codebook_sise"))
      << loaded.status().message();
}

TEST(ConfigTest, TypeErrorsNameTheKeyAndTheValue) {
  std::string m = ParseError("model:\n  width: wide\n");
  EXPECT_TRUE(Contains(m, "test.yaml:2: model.width")) << m;
  EXPECT_TRUE(Contains(m, "'wide'")) << m;
  m = ParseError("model:\n  heads: 2.5\n");
  EXPECT_TRUE(Contains(m, "model.heads")) << m;
  m = ParseError("model:\n  gnn: perhaps\n");
  EXPECT_TRUE(Contains(m, "model.gnn")) << m;
  m = ParseError("train:\n  lr: fast\n");
  EXPECT_TRUE(Contains(m, "train.lr")) << m;
  m = ParseError("model:\n  width: [16, 32]\n");
  EXPECT_TRUE(Contains(m, "model.width: expected a scalar")) << m;
  m = ParseError("model: 16\n");
  EXPECT_TRUE(Contains(m, "model: expected a mapping")) << m;
  m = ParseError("- a\n- b\n");
  EXPECT_TRUE(Contains(m, "test.yaml")) << m;
  m = ParseError("model:\n  width: [16\n");
  EXPECT_TRUE(Contains(m, "test.yaml: line")) << m;
  // Ints that do not fit are type errors, not wrap-arounds.
  m = ParseError("train:\n  steps: 99999999999\n");
  EXPECT_TRUE(Contains(m, "train.steps")) << m;
}

TEST(ConfigTest, ValidateNamesTheKey) {
  struct Case {
    std::string yaml, key;
  };
  const std::vector<Case> cases = {
      {"model:\n  width: 16\n  heads: 3\n", "model.heads"},
      {"model:\n  width: 4\n  heads: 2\n", "model.width"},
      {"model:\n  ff_mult: 0\n", "model.ff_mult"},
      {"model:\n  encoder_blocks: -1\n", "model.encoder_blocks"},
      {"model:\n  sinusoid_freqs: 0\n", "model.sinusoid_freqs"},
      {"model:\n  max_frames: 32\n", "model.max_frames"},  // window 64
      {"bottleneck:\n  kind: gan\n", "bottleneck.kind"},
      {"bottleneck:\n  downsample: 3\n", "bottleneck.downsample"},
      {"bottleneck:\n  layers: 0\n", "bottleneck.layers"},
      {"bottleneck:\n  codebook_size: 1\n", "bottleneck.codebook_size"},
      {"bottleneck:\n  ema_decay: 1.0\n", "bottleneck.ema_decay"},
      {"bottleneck:\n  quantizer_dropout: 1.5\n", "bottleneck.quantizer_dropout"},
      {"data:\n  window: 66\n", "data.window"},  // not a multiple of 4
      {"data:\n  window: 4\n", "data.window"},
      {"data:\n  overlap: 40\n", "data.overlap"},
      {"data:\n  min_frames: 2\n", "data.min_frames"},  // under the down-sampling
      {"data:\n  min_frames: 100\n", "data.min_frames"},
      {"data:\n  fps: 0\n", "data.fps"},
      {"data:\n  creature_share: 2\n", "data.creature_share"},
      {"train:\n  batch: 0\n", "train.batch"},
      {"train:\n  batch: 2\n  rigs_per_step: 3\n", "train.rigs_per_step"},
      {"train:\n  steps: -1\n", "train.steps"},
      {"train:\n  lr: 0\n", "train.lr"},
      {"train:\n  log_every: 0\n", "train.log_every"},
  };
  for (const Case& c : cases) {
    const std::string m = ParseError(c.yaml);
    EXPECT_TRUE(Contains(m, "test.yaml: " + c.key + ":")) << c.yaml << " -> " << m;
  }
  // Validate() itself, on a struct.
  TokenizerConfig config;
  config.model.heads = 5;
  EXPECT_TRUE(Contains(config.Validate().message(), "model.heads: must divide model.width (64)"))
      << config.Validate().message();
}

TEST(ConfigTest, MissingFileIsAnErrorNamingIt) {
  auto c = LoadTokenizerConfig("/nonexistent/anyrig.yaml");
  ASSERT_FALSE(c.ok());
  EXPECT_TRUE(Contains(c.status().message(), "/nonexistent/anyrig.yaml"));
}

TEST(ConfigTest, YamlRoundTripIsExact) {
  for (const char* name : {"tiny", "small", "base"}) {
    auto c = LoadTokenizerConfig(SourceFile(std::string("configs/tokenizer/") + name + ".yaml"));
    ASSERT_TRUE(c.ok()) << c.status().message();
    const std::string yaml = TokenizerConfigToYaml(*c);
    auto back = ParseTokenizerConfig(yaml, "round trip");
    ASSERT_TRUE(back.ok()) << back.status().message() << "\n" << yaml;
    EXPECT_EQ(TokenizerConfigToYaml(*back), yaml) << name;
    EXPECT_EQ(back->name, c->name);
    EXPECT_EQ(back->model.width, c->model.width);
    EXPECT_DOUBLE_EQ(back->train.lr, c->train.lr);
  }
  // Every kind of field, away from its default; doubles survive bit for bit.
  TokenizerConfig c;
  c.name = "odd_one";
  c.model.gnn = false;
  c.model.text = false;
  c.bottleneck.kind = "vae";
  c.bottleneck.kl_weight = 1.0 / 3.0;
  c.data.contact_height = 0.1 + 0.2;
  c.loss.smooth = 1e-300;
  c.train.lr = 7e-7;
  c.train.steps = 123456;
  ASSERT_TRUE(c.Validate().ok()) << c.Validate().message();
  auto back = ParseTokenizerConfig(TokenizerConfigToYaml(c), "round trip");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->name, "odd_one");
  EXPECT_FALSE(back->model.gnn);
  EXPECT_FALSE(back->model.text);
  EXPECT_TRUE(back->model.modulation);
  EXPECT_EQ(back->bottleneck.kind, "vae");
  EXPECT_EQ(back->bottleneck.kl_weight, 1.0 / 3.0);
  EXPECT_EQ(back->data.contact_height, 0.1 + 0.2);
  EXPECT_EQ(back->loss.smooth, 1e-300);
  EXPECT_EQ(back->train.lr, 7e-7);
  EXPECT_EQ(back->train.steps, 123456);
  EXPECT_EQ(TokenizerConfigToYaml(*back), TokenizerConfigToYaml(c));
}

// Regression test of a fixed bug (tokenizer/config.cc, TokenizerConfigToYaml): strings are printed unquoted, so a name
// that YAML reads differently ("", "v2: wide", "#3", " padded ") does not parse back; the model
// file stores this text, so such a model could not be loaded again.
TEST(ConfigTest, NamesThatNeedQuotingRoundTrip) {
  for (const std::string name : {"", "v2: wide", "#3", " padded "}) {
    TokenizerConfig c;
    c.name = name;
    auto back = ParseTokenizerConfig(TokenizerConfigToYaml(c), "round trip");
    ASSERT_TRUE(back.ok()) << "'" << name << "': " << back.status().message();
    EXPECT_EQ(back->name, name);
  }
}

// Regression test of a fixed bug (tokenizer/config.cc, TokenizerConfig::Validate): data.overlap need not be a multiple
// of bottleneck.downsample, but MotionCodec::Windows steps by window - overlap, so window
// starts fall between token boundaries and Tokenize / DecodeTokens mix up which frames a token
// stands for (see MotionCodecTest.DISABLED_TokensOfMisalignedWindowsMatchTheirFrames).
TEST(ConfigTest, OverlapMustBeAMultipleOfDownsample) {
  const std::string m = ParseError("data:\n  window: 16\n  overlap: 6\n  min_frames: 8\n");
  EXPECT_TRUE(Contains(m, "data.overlap")) << m;
}

}  // namespace
}  // namespace anyrig::tokenizer

namespace anyrig::tokenizer {
namespace {

// Inputs the fuzzer (tests/fuzz/config_fuzz.cc) once crashed the parser with: each must now be
// a clear error naming the file (tests/generator replays them through the generator config).
TEST(ConfigTest, FuzzFindingsAreClearErrors) {
  const std::string dir = testing_support::SourceFile("tests/fuzz/regressions/config");
  int seen = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string text = testing_support::ReadText(entry.path().string());
    auto t = ParseTokenizerConfig(text, "finding.yaml");
    ASSERT_FALSE(t.ok()) << entry.path();
    EXPECT_NE(t.status().message().find("finding.yaml"), std::string::npos) << t.status().message();
    ++seen;
  }
  EXPECT_GT(seen, 0);
}

// Keys added after 0.2 stay out of the YAML at their defaults: the YAML is part of a model's
// hash, which generator files record, so the shipped pair must keep matching.
TEST(TokenizerConfigTest, LaterKeysAtTheirDefaultsLeaveTheYamlAsBefore) {
  TokenizerConfig c;
  const std::string plain = TokenizerConfigToYaml(c);
  EXPECT_EQ(plain.find("rig_variants"), std::string::npos) << plain;
  EXPECT_EQ(plain.find("retarget_share"), std::string::npos) << plain;
  c.train.rig_variants = 8;
  c.train.retarget_share = 0.25;
  const std::string yaml = TokenizerConfigToYaml(c);
  EXPECT_NE(yaml.find("rig_variants: 8"), std::string::npos) << yaml;
  auto back = ParseTokenizerConfig(yaml, "dumped.yaml");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->train.rig_variants, 8);
  EXPECT_EQ(back->train.retarget_share, 0.25);
  c.train.retarget_share = 1.5;
  EXPECT_NE(c.Validate().message().find("train.retarget_share"), std::string::npos);
  c.train.retarget_share = 0.25;
  EXPECT_EQ(plain.find("reference_share"), std::string::npos) << plain;
  c.train.reference_share = 0.7;
  auto own = ParseTokenizerConfig(TokenizerConfigToYaml(c), "dumped.yaml");
  ASSERT_TRUE(own.ok()) << own.status().message();
  EXPECT_EQ(own->train.reference_share, 0.7);
  c.train.reference_share = -0.1;
  EXPECT_NE(c.Validate().message().find("train.reference_share"), std::string::npos);
  c.train.reference_share = 0;
  EXPECT_EQ(plain.find("weight_average"), std::string::npos) << plain;
  c.train.weight_average = 0.998;
  auto averaged = ParseTokenizerConfig(TokenizerConfigToYaml(c), "dumped.yaml");
  ASSERT_TRUE(averaged.ok()) << averaged.status().message();
  EXPECT_EQ(averaged->train.weight_average, 0.998);
  c.train.weight_average = 1.0;
  EXPECT_NE(c.Validate().message().find("train.weight_average: must be in [0, 1)"),
            std::string::npos);
}

}  // namespace
}  // namespace anyrig::tokenizer
