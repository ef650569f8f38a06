// Token files: every field round trips, nested source paths stay one group, and reading is
// strict about format, version, widths, types and attributes, naming the file and the clip.
#include "pipeline/tokens_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <utility>
#include <vector>

#include "tests/tokenizer/tokenizer_test_util.h"
#include "tokenizer/hdf5_io.h"

namespace anyrig::pipeline {
namespace {

using testing_support::ScopedTempDir;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TokensFile Example() {
  torch::manual_seed(0);
  TokensFile f;
  f.model_hash = "0123456789abcdef";
  f.layers = 6;
  f.codebook_size = 512;
  f.downsample = 4;
  f.model_fps = 20;
  TokenClip a;
  a.source = "data/cmu/02_01.bvh";
  a.name = TokenGroupName(a.source);
  a.fps = 120.0048;
  a.frames = 343;
  a.model_frames = 57;
  a.rig_hash = "fedcba9876543210";
  a.captions = {"a person walks forward", "walking: slowly, then faster"};
  a.tokens = torch::randint(0, 512, {15, 6}, torch::kInt);
  TokenClip b;
  b.source = "fox.bvh";
  b.name = TokenGroupName(b.source);
  b.fps = 24;
  b.frames = 2;
  b.model_frames = 1;
  b.rig_hash = "1111222233334444";
  b.tokens = torch::tensor({{1, 2, 3, 4, 5, 511}}, torch::kInt);
  f.clips = {a, b};
  return f;
}

TEST(TokensFileTest, GroupNamesKeepNestedPathsOneLevel) {
  EXPECT_EQ(TokenGroupName("data/cmu/02_01.bvh"), "data|cmu|02_01.bvh");
  EXPECT_EQ(TokenGroupName("walk.bvh"), "walk.bvh");
  EXPECT_EQ(TokenGroupName("/abs/walk.bvh"), "|abs|walk.bvh");
  EXPECT_EQ(TokenGroupName(""), "clip");
}

TEST(TokensFileTest, EveryFieldRoundTrips) {
  ScopedTempDir dir;
  const TokensFile f = Example();
  const std::string path = dir.File("tokens.h5");
  ASSERT_TRUE(WriteTokensFile(path, f).ok());
  EXPECT_EQ(dir.Entries(), std::vector<std::string>{"tokens.h5"});
  auto back = ReadTokensFile(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->model_hash, f.model_hash);
  EXPECT_EQ(back->layers, 6);
  EXPECT_EQ(back->codebook_size, 512);
  EXPECT_EQ(back->downsample, 4);
  EXPECT_EQ(back->model_fps, 20);
  ASSERT_EQ(back->clips.size(), 2u);
  // Clips come back sorted by group name.
  for (const TokenClip& want : f.clips) {
    const TokenClip* got = nullptr;
    for (const TokenClip& c : back->clips) {
      if (c.name == want.name) got = &c;
    }
    ASSERT_NE(got, nullptr) << want.name;
    EXPECT_EQ(got->source, want.source);
    EXPECT_EQ(got->fps, want.fps);
    EXPECT_EQ(got->frames, want.frames);
    EXPECT_EQ(got->model_frames, want.model_frames);
    EXPECT_EQ(got->rig_hash, want.rig_hash);
    EXPECT_EQ(got->captions, want.captions);
    EXPECT_EQ(got->tokens.scalar_type(), torch::kInt);
    EXPECT_TRUE(torch::equal(got->tokens, want.tokens)) << want.name;
  }
  EXPECT_EQ(back->clips[0].name, "data|cmu|02_01.bvh");
  // int64 tokens are stored as int32.
  TokensFile wide = f;
  wide.clips[0].tokens = wide.clips[0].tokens.to(torch::kLong);
  ASSERT_TRUE(WriteTokensFile(path, wide).ok());
  EXPECT_EQ(ReadTokensFile(path)->clips[0].tokens.scalar_type(), torch::kInt);
  // A file without clips is a valid (empty) tokens file.
  TokensFile empty = f;
  empty.clips.clear();
  ASSERT_TRUE(WriteTokensFile(path, empty).ok());
  auto none = ReadTokensFile(path);
  ASSERT_TRUE(none.ok()) << none.status().message();
  EXPECT_TRUE(none->clips.empty());
}

TEST(TokensFileTest, DuplicateClipNamesAreAnErrorAndWriteNothing) {
  ScopedTempDir dir;
  TokensFile f = Example();
  f.clips[1].name = f.clips[0].name;
  const Status s = WriteTokensFile(dir.File("dup.h5"), f);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s.message(), dir.File("dup.h5"))) << s.message();
  EXPECT_TRUE(dir.Entries().empty());
}

// Writes a tokens file by hand: the valid layout, then `edit` on the writer.
struct Layout {
  std::map<std::string, std::string> strings = {{"format", "anyrig-tokens"},
                                                {"model_hash", "0123456789abcdef"}};
  std::map<std::string, int64_t> ints = {{"format_version", kTokensFormatVersion},
                                         {"layers", 6},
                                         {"codebook_size", 512},
                                         {"downsample", 4},
                                         {"clips", 1}};
  std::map<std::string, double> doubles = {{"model_fps", 20}};
  torch::Tensor tokens = torch::zeros({3, 6}, torch::kInt);
  std::map<std::string, std::string> clip_strings = {
      {"source", "walk.bvh"}, {"rig_hash", "r"}, {"model_hash", "0123456789abcdef"}};
  std::map<std::string, int64_t> clip_ints = {{"frames", 12}, {"model_frames", 12}};
  std::map<std::string, double> clip_doubles = {{"fps", 20}};
};

std::string WriteLayout(const std::string& path, const Layout& l) {
  auto w = tokenizer::Hdf5Writer::Create(path);
  EXPECT_TRUE(w.ok());
  for (const auto& [k, v] : l.strings) EXPECT_TRUE((*w)->WriteString("", k, v).ok());
  for (const auto& [k, v] : l.ints) EXPECT_TRUE((*w)->WriteInt("", k, v).ok());
  for (const auto& [k, v] : l.doubles) EXPECT_TRUE((*w)->WriteDouble("", k, v).ok());
  const std::string g = "clips/walk.bvh";
  if (l.tokens.defined()) {
    EXPECT_TRUE((*w)->WriteTensor(g + "/tokens", l.tokens).ok());
  }
  for (const auto& [k, v] : l.clip_strings) EXPECT_TRUE((*w)->WriteString(g, k, v).ok());
  for (const auto& [k, v] : l.clip_ints) EXPECT_TRUE((*w)->WriteInt(g, k, v).ok());
  for (const auto& [k, v] : l.clip_doubles) EXPECT_TRUE((*w)->WriteDouble(g, k, v).ok());
  EXPECT_TRUE((*w)->Commit().ok());
  return path;
}

class TokensFileLayoutTest : public ::testing::Test {
 protected:
  // Reads a hand-written file that must fail; returns the message (which names the file).
  std::string ReadError(const std::function<void(Layout*)>& edit) {
    Layout l;
    edit(&l);
    const std::string path = WriteLayout(dir_.File("t" + std::to_string(++n_) + ".h5"), l);
    auto r = ReadTokensFile(path);
    EXPECT_FALSE(r.ok()) << "read " << path;
    const std::string m = r.ok() ? std::string() : r.status().message();
    EXPECT_TRUE(Contains(m, path)) << m;
    return m;
  }
  ScopedTempDir dir_;
  int n_ = 0;
};

TEST_F(TokensFileLayoutTest, TheHandWrittenLayoutReads) {
  auto r = ReadTokensFile(WriteLayout(dir_.File("ok.h5"), Layout{}));
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_EQ(r->clips.size(), 1u);
  EXPECT_EQ(r->clips[0].source, "walk.bvh");
  EXPECT_TRUE(r->clips[0].captions.empty());  // captions are optional
}

TEST_F(TokensFileLayoutTest, WrongFormatOrVersion) {
  std::string m = ReadError([](Layout* l) { l->strings["format"] = "anyrig-tokenizer"; });
  EXPECT_TRUE(Contains(m, "not an anyrig tokens file (format 'anyrig-tokenizer')")) << m;
  m = ReadError([](Layout* l) { l->strings.erase("format"); });
  EXPECT_TRUE(Contains(m, "no 'format' attribute")) << m;
  m = ReadError([](Layout* l) { l->ints["format_version"] = kTokensFormatVersion + 1; });
  EXPECT_TRUE(Contains(m, "tokens format_version " + std::to_string(kTokensFormatVersion + 1)))
      << m;
  m = ReadError([](Layout* l) { l->ints.erase("format_version"); });
  EXPECT_TRUE(Contains(m, "format_version")) << m;
}

TEST_F(TokensFileLayoutTest, WrongWidthOrType) {
  std::string m = ReadError([](Layout* l) { l->tokens = torch::zeros({3, 5}, torch::kInt); });
  EXPECT_TRUE(Contains(m, "clip 'walk.bvh'")) << m;
  EXPECT_TRUE(Contains(m, "int32 [T', 6]")) << m;
  EXPECT_TRUE(Contains(m, "[3, 5]")) << m;
  m = ReadError([](Layout* l) { l->ints["layers"] = 8; });
  EXPECT_TRUE(Contains(m, "int32 [T', 8]")) << m;
  m = ReadError([](Layout* l) { l->tokens = torch::zeros({3, 6}, torch::kLong); });
  EXPECT_TRUE(Contains(m, "must be int32")) << m;
  m = ReadError([](Layout* l) { l->tokens = torch::zeros({3, 6}, torch::kFloat); });
  EXPECT_TRUE(Contains(m, "must be int32")) << m;
  m = ReadError([](Layout* l) { l->tokens = torch::zeros({18}, torch::kInt); });
  EXPECT_TRUE(Contains(m, "walk.bvh")) << m;
  m = ReadError([](Layout* l) { l->tokens = torch::Tensor(); });
  EXPECT_TRUE(Contains(m, "clips/walk.bvh/tokens")) << m;
}

TEST_F(TokensFileLayoutTest, IdsOutsideTheCodebookAndImplausibleNumbers) {
  std::string m = ReadError([](Layout* l) { l->tokens[2][4] = 512; });
  EXPECT_TRUE(Contains(m, "clip 'walk.bvh': token 512 at row 2, layer 4 is outside the codebook of 512"))
      << m;
  m = ReadError([](Layout* l) { l->tokens[0][0] = -3; });
  EXPECT_TRUE(Contains(m, "token -3 at row 0, layer 0")) << m;
  for (auto [key, value] : std::vector<std::pair<const char*, int64_t>>{
           {"layers", 0}, {"layers", int64_t{1} << 40}, {"codebook_size", -1}, {"downsample", 0}}) {
    m = ReadError([&](Layout* l) { l->ints[key] = value; });
    EXPECT_TRUE(Contains(m, "implausible token format")) << key << ": " << m;
  }
  m = ReadError([](Layout* l) { l->doubles["model_fps"] = std::nan(""); });
  EXPECT_TRUE(Contains(m, "implausible token format")) << m;
  m = ReadError([](Layout* l) { l->clip_doubles["fps"] = 0; });
  EXPECT_TRUE(Contains(m, "clip 'walk.bvh': fps 0")) << m;
  m = ReadError([](Layout* l) { l->clip_ints["frames"] = -1; });
  EXPECT_TRUE(Contains(m, "frames -1")) << m;
  // a file's bytes are quoted escaped: no terminal control sequence reaches the user
  m = ReadError([](Layout* l) { l->strings["format"] = "\x1b[2J\xff"; });
  EXPECT_TRUE(Contains(m, "(format '\\x1b[2J\\xff')")) << m;
}

TEST(TokensFileRegressionTest, FuzzFindingsAreClearErrors) {
  // tests/fuzz/regressions/tokens: inputs that once broke the reader (scripts/fuzz.sh)
  const std::string dir = std::string(ANYRIG_SOURCE_DIR) + "/tests/fuzz/regressions/tokens";
  auto r = ReadTokensFile(dir + "/id_outside_codebook.h5");
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(r.status().message(), "is outside the codebook")) << r.status().message();
}

TEST_F(TokensFileLayoutTest, MissingAttributes) {
  for (const char* root : {"model_hash"}) {
    const std::string m = ReadError([&](Layout* l) { l->strings.erase(root); });
    EXPECT_TRUE(Contains(m, root)) << m;
  }
  for (const char* root : {"layers", "codebook_size", "downsample"}) {
    const std::string m = ReadError([&](Layout* l) { l->ints.erase(root); });
    EXPECT_TRUE(Contains(m, root)) << m;
  }
  std::string m = ReadError([](Layout* l) { l->doubles.erase("model_fps"); });
  EXPECT_TRUE(Contains(m, "model_fps")) << m;
  for (const char* clip : {"source", "rig_hash"}) {
    const std::string e = ReadError([&](Layout* l) { l->clip_strings.erase(clip); });
    EXPECT_TRUE(Contains(e, clip)) << e;
    EXPECT_TRUE(Contains(e, "clip 'walk.bvh'")) << e;
  }
  for (const char* clip : {"frames", "model_frames"}) {
    const std::string e = ReadError([&](Layout* l) { l->clip_ints.erase(clip); });
    EXPECT_TRUE(Contains(e, clip)) << e;
  }
  m = ReadError([](Layout* l) { l->clip_doubles.erase("fps"); });
  EXPECT_TRUE(Contains(m, "'fps'")) << m;
  // An attribute of the wrong kind.
  m = ReadError([](Layout* l) {
    l->clip_ints.erase("frames");
    l->clip_strings["frames"] = "twelve";
  });
  EXPECT_TRUE(Contains(m, "frames")) << m;
}

TEST_F(TokensFileLayoutTest, NotATokensFileAtAll) {
  const std::string text = dir_.File("text.h5");
  testing_support::WriteText(text, "tokens\n");
  auto r = ReadTokensFile(text);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(r.status().message(), text + ": not an HDF5 file"));
  auto missing = ReadTokensFile(dir_.File("none.h5"));
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(Contains(missing.status().message(), dir_.File("none.h5")));
  // A truncated tokens file.
  const std::string good = WriteLayout(dir_.File("good.h5"), Layout{});
  const std::string bytes = testing_support::ReadText(good);
  testing_support::WriteText(dir_.File("cut.h5"), bytes.substr(0, bytes.size() / 2));
  auto cut = ReadTokensFile(dir_.File("cut.h5"));
  ASSERT_FALSE(cut.ok());
  EXPECT_TRUE(Contains(cut.status().message(), dir_.File("cut.h5")));
}

}  // namespace
}  // namespace anyrig::pipeline
