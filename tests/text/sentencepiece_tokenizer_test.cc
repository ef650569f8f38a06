// SentencePiece runs in anyrig_spm.so next to LibTorch: the module is found from the build
// tree and from an installed layout, and encodes correctly while tensors are alive.
#include "text/sentencepiece_tokenizer.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "text/sentence_encoder.h"
#include "text/use_lite.h"
#include "text/weight_file.h"

namespace anyrig::text {
namespace {

namespace fs = std::filesystem;

// A tiny vocabulary in the USE layout: ids 0-5 reserved.
std::vector<VocabEntry> TinyVocab() {
  return {{"\xef\xbf\xbd", 0.0f},
          {"<s>", 0.0f},
          {"</s>", 0.0f},
          {"extra_token_id_1", 0.0f},
          {"extra_token_id_2", 0.0f},
          {"extra_token_id_3", 0.0f},
          {"\xe2\x96\x81", -2.0f},  // 6: U+2581
          {"\xe2\x96\x81"
           "a",
           -1.0f},       // 7
          {"b", -3.0f},  // 8
          {"\xe2\x96\x81"
           "ab",
           -2.5f},  // 9
          {"\xe2\x96\x81"
           ":",
           std::nullopt},           // 10: null score, like vocab.json's
          {":", std::nullopt},      // 11
          {"b", -4.0f},             // 12: duplicate of 8; the last copy wins
          {"a", -5.0f},             // 13
          {"\xc3\xa9", -1.0f},      // 14: precomposed e-acute
          {"\xe1\xbb\x91", -1.0f},  // 15: U+1ED1, o with circumflex and acute
          {"f", -1.0f},             // 16
          {"\xc3\xad", -1.0f}};     // 17: i-acute
}

const SpmModule& Module() {
  auto module = SpmModule::Get();
  EXPECT_TRUE(module.ok()) << module.status().message();
  return **module;
}

SentencePieceTokenizer TinyTokenizer() {
  auto model = BuildSentencePieceModel(Module(), TinyVocab());
  EXPECT_TRUE(model.ok()) << model.status().message();
  auto tokenizer = SentencePieceTokenizer::Load(Module(), *model);
  EXPECT_TRUE(tokenizer.ok()) << tokenizer.status().message();
  return std::move(*tokenizer);
}

std::vector<int> Ids(const SentencePieceTokenizer& tokenizer, const std::string& text) {
  auto ids = tokenizer.Encode(text);
  EXPECT_TRUE(ids.ok()) << ids.status().message();
  return ids.ok() ? *ids : std::vector<int>{-1};
}

TEST(SentencePieceTokenizerTest, FollowsTheJavaScriptRules) {
  const SentencePieceTokenizer tokenizer = TinyTokenizer();
  EXPECT_EQ(Ids(tokenizer, ""), std::vector<int>{});
  EXPECT_EQ(Ids(tokenizer, "ab"), (std::vector<int>{9}));
  EXPECT_EQ(Ids(tokenizer, "a b"), (std::vector<int>{7, 6, 12}));      // duplicate: last id
  EXPECT_EQ(Ids(tokenizer, "a  b"), (std::vector<int>{7, 6, 6, 12}));  // spaces kept
  EXPECT_EQ(Ids(tokenizer, " a"), (std::vector<int>{6, 7}));
  // Unknown characters: one id 0 for a run of them.
  EXPECT_EQ(Ids(tokenizer,
                "a\xf0\x9f\x98\x80\xf0\x9f\x98\x80"
                "b"),
            (std::vector<int>{7, 0, 12}));
  // NFKC: e + combining acute composes to the precomposed piece.
  EXPECT_EQ(Ids(tokenizer, "a \x65\xcc\x81"), (std::vector<int>{7, 6, 14}));
  // ...and a precomposed letter followed by a mark, as NFKC does (o-circumflex + acute).
  EXPECT_EQ(Ids(tokenizer, "a \xc3\xb4\xcc\x81"), (std::vector<int>{7, 6, 15}));
  EXPECT_EQ(Ids(tokenizer, "a o\xcc\x82\xcc\x81"), (std::vector<int>{7, 6, 15}));
  // A compatibility expansion then a mark: NFKC makes U+FB01 (fi) + acute "f" + i-acute.
  EXPECT_EQ(Ids(tokenizer, "a \xef\xac\x81\xcc\x81"), (std::vector<int>{7, 6, 16, 17}));
  // A zero-score first piece loses to the separator alone (JavaScript's best == 0 rule)...
  EXPECT_EQ(Ids(tokenizer, ":"), (std::vector<int>{6, 11}));
  // ...but inside the text it wins.
  EXPECT_EQ(Ids(tokenizer, "a :"), (std::vector<int>{7, 10}));
}

TEST(SentencePieceTokenizerTest, RejectsInvalidUtf8) {
  const SentencePieceTokenizer tokenizer = TinyTokenizer();
  EXPECT_FALSE(tokenizer.Encode("a\xff").ok());
  EXPECT_FALSE(tokenizer.Encode("\xc3").ok());
  EXPECT_FALSE(tokenizer.Encode("\xc0\xaf").ok());      // overlong '/'
  EXPECT_FALSE(tokenizer.Encode("\xed\xa0\x80").ok());  // surrogate
}

TEST(SentencePieceTokenizerTest, RejectsBadModels) {
  EXPECT_FALSE(SentencePieceTokenizer::Load(Module(), "not a model").ok());
  std::vector<VocabEntry> vocab = TinyVocab();
  vocab.resize(4);
  EXPECT_FALSE(BuildSentencePieceModel(Module(), vocab).ok());
  vocab = TinyVocab();
  vocab[8].piece = "";
  EXPECT_FALSE(BuildSentencePieceModel(Module(), vocab).ok());
}

// LibTorch pulls libprotobuf 3.21 into this process; SentencePiece's own protobuf-lite must
// not meet it. Build, load and encode with live tensors on both sides of each call.
TEST(SentencePieceTokenizerTest, WorksInOneProcessWithLibTorch) {
  std::ifstream maps("/proc/self/maps");
  std::stringstream text;
  text << maps.rdbuf();
  EXPECT_NE(text.str().find("libprotobuf.so"), std::string::npos)
      << "the test means nothing unless LibTorch's libprotobuf is loaded";
  // The program itself must not depend on libsentencepiece: only anyrig_spm.so does.
  const std::string ldd_command = "ldd '" + fs::read_symlink("/proc/self/exe").string() + "' 2>&1";
  FILE* ldd = popen(ldd_command.c_str(), "r");
  ASSERT_NE(ldd, nullptr);
  std::string needed;
  char buffer[512];
  while (fgets(buffer, sizeof(buffer), ldd) != nullptr) needed += buffer;
  pclose(ldd);
  EXPECT_NE(needed.find("libtorch"), std::string::npos) << needed;
  EXPECT_EQ(needed.find("libsentencepiece"), std::string::npos) << needed;
  torch::manual_seed(0);
  const torch::Tensor a = torch::randn({64, 64});
  const SentencePieceTokenizer tokenizer = TinyTokenizer();
  const torch::Tensor b = torch::matmul(a, a);
  EXPECT_EQ(Ids(tokenizer, "ab a"), (std::vector<int>{9, 7}));
  EXPECT_TRUE(torch::allclose(b, torch::matmul(a, a)));
}

TEST(SpmModuleTest, FoundInBuildTreeAndInstalledLayout) {
  unsetenv("ANYRIG_SPM_MODULE");
  auto from_build = SpmModule::Locate("/nonexistent/bin");
  ASSERT_TRUE(from_build.ok()) << from_build.status().message();

  // An installed tree: <prefix>/bin/anyrig and <prefix>/lib/anyrig/anyrig_spm.so.
  const fs::path prefix =
      fs::temp_directory_path() / ("anyrig_spm_test_" + std::to_string(getpid()));
  fs::create_directories(prefix / "bin");
  fs::create_directories(prefix / "lib/anyrig");
  fs::copy_file(*from_build, prefix / "lib/anyrig/anyrig_spm.so",
                fs::copy_options::overwrite_existing);
  auto installed = SpmModule::Locate((prefix / "bin").string());
  ASSERT_TRUE(installed.ok()) << installed.status().message();
  EXPECT_EQ(fs::canonical(*installed), fs::canonical(prefix / "lib/anyrig/anyrig_spm.so"));
  auto module = SpmModule::Open(*installed);
  ASSERT_TRUE(module.ok()) << module.status().message();
  auto model = BuildSentencePieceModel(**module, TinyVocab());
  ASSERT_TRUE(model.ok()) << model.status().message();
  auto tokenizer = SentencePieceTokenizer::Load(**module, *model);
  ASSERT_TRUE(tokenizer.ok());
  EXPECT_EQ(Ids(*tokenizer, "ab"), (std::vector<int>{9}));

  setenv("ANYRIG_SPM_MODULE", "/nonexistent/anyrig_spm.so", 1);
  EXPECT_EQ(SpmModule::CandidatePaths("/x").front(), "/nonexistent/anyrig_spm.so");
  unsetenv("ANYRIG_SPM_MODULE");
  EXPECT_FALSE(SpmModule::Open("/nonexistent/anyrig_spm.so").ok());
  fs::remove_all(prefix);
}

}  // namespace
}  // namespace anyrig::text
