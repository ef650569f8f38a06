#include "skeleton/manifest.h"

#include <set>

#include <gtest/gtest.h>

namespace anyrig {
namespace {

TEST(ManifestTest, ParsesFieldsCaptionsEscapesAndSkipsUnknownKeys) {
  const std::string text =
      "{\"file\": \"a/b.bvh\", \"source\": \"s\", \"species\": \"fox\", \"family\": \"quadruped\", "
      "\"skeleton\": \"Fox\", \"captions\": [\"a fox \\\"runs\\\"\", \"caf\\u00e9 \\ud83d\\ude00\"], "
      "\"split\": \"train\", \"fps\": 24, \"extra\": {\"k\": [1, \"]\"]}}\n"
      "\n"
      "{\"file\": \"c.bvh\"}\r\n";
  auto entries = ParseManifest(text, "m.jsonl");
  ASSERT_TRUE(entries.ok()) << entries.status().message();
  ASSERT_EQ(entries->size(), 2u);
  const ManifestEntry& e = (*entries)[0];
  EXPECT_EQ(e.file, "a/b.bvh");
  EXPECT_EQ(e.skeleton, "Fox");
  EXPECT_EQ(e.split, "train");
  ASSERT_EQ(e.captions.size(), 2u);
  EXPECT_EQ(e.captions[0], "a fox \"runs\"");
  EXPECT_EQ(e.captions[1], "caf\xc3\xa9 \xf0\x9f\x98\x80");
  EXPECT_EQ((*entries)[1].file, "c.bvh");
  EXPECT_EQ((*entries)[1].line, 3);
}

TEST(ManifestTest, ErrorsNameTheLineAndTheProblem) {
  struct Case {
    const char* text;
    const char* expected;
  };
  for (const Case& c : {Case{"{\"file\": \"a\"}\n{\"file\": \"b\"", "m.jsonl:2"},
                        Case{"{\"source\": \"x\"}", "missing \"file\""},
                        Case{"[1, 2]", "expected '{'"},
                        Case{"{\"file\": 3}", "key \"file\""},
                        Case{"{\"file\": \"a\", \"captions\": \"one\"}", "list of strings"},
                        Case{"{\"file\": \"a\"} trailing", "expected end of input"},
                        Case{"{\"file\": \"a\\q\"}", "after backslash"},
                        Case{"{\"file\": \"a\", \"segments\": [{\"start_s\": 2, \"end_s\": 1}]}",
                             "segments[0]"}}) {
    auto r = ParseManifest(c.text, "m.jsonl");
    ASSERT_FALSE(r.ok()) << c.text;
    EXPECT_NE(r.status().message().find(c.expected), std::string::npos) << r.status().message();
    EXPECT_NE(r.status().message().find("m.jsonl:"), std::string::npos) << r.status().message();
  }
  EXPECT_FALSE(ReadManifest("/nonexistent/manifest.jsonl").ok());
}

TEST(ManifestTest, SegmentsCaptionPartsOfAClip) {
  auto entries = ParseManifest(
      "{\"file\": \"a.bvh\", \"segments\": [{\"start_s\": 1.2, \"end_s\": 10.65, "
      "\"captions\": [\"a man crawls\"]}, {\"start_s\": 0, \"end_s\": 1}]}\n",
      "m.jsonl");
  ASSERT_TRUE(entries.ok()) << entries.status().message();
  const auto& segments = (*entries)[0].segments;
  ASSERT_EQ(segments.size(), 2u);
  EXPECT_DOUBLE_EQ(segments[0].start_s, 1.2);
  EXPECT_DOUBLE_EQ(segments[0].end_s, 10.65);
  EXPECT_EQ(segments[0].captions, std::vector<std::string>{"a man crawls"});
  EXPECT_TRUE(segments[1].captions.empty());
}

TEST(ManifestTest, AHundredMegabyteLineIsReadOrRefusedWithAShortMessage) {
  // a caption of 100 MB: a correct result; 100 MB of garbage after a good line: an error
  // naming line 2 that quotes only a few dozen bytes
  const std::string caption(100 << 20, 'c');
  auto r = ParseManifest("{\"file\": \"a.bvh\", \"captions\": [\"" + caption + "\"]}\n", "m.jsonl");
  ASSERT_TRUE(r.ok()) << r.status().message().substr(0, 300);
  ASSERT_EQ(r->size(), 1u);
  EXPECT_EQ((*r)[0].captions.at(0).size(), caption.size());
  auto bad = ParseManifest("{\"file\": \"a.bvh\"}\n" + std::string(100 << 20, '\x01'), "m.jsonl");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("m.jsonl:2"), std::string::npos) << bad.status().message().substr(0, 300);
  EXPECT_LT(bad.status().message().size(), 300u) << bad.status().message().substr(0, 300);
}

TEST(ManifestTest, ClipPathsAreBesideTheManifestUnlessAbsolute) {
  ManifestEntry e;
  e.file = "cmu/02_01.bvh";
  EXPECT_EQ(ManifestClipPath("/data/manifest.jsonl", e), "/data/cmu/02_01.bvh");
  EXPECT_EQ(ManifestClipPath("manifest.jsonl", e), "./cmu/02_01.bvh");
  e.file = "/elsewhere/walk.bvh";
  EXPECT_EQ(ManifestClipPath("/data/manifest.jsonl", e), "/elsewhere/walk.bvh");
}

TEST(ManifestTest, ReadsTheSharedManifest) {
  const std::string path = std::string(ANYRIG_SHARED_DIR) + "/data/manifest.jsonl";
  auto entries = ReadManifest(path);
  if (!entries.ok()) GTEST_SKIP() << entries.status().message();
  EXPECT_EQ(entries->size(), 1182u);
  std::set<std::string> splits, skeletons;
  for (const ManifestEntry& e : *entries) {
    splits.insert(e.split);
    skeletons.insert(e.skeleton);
    // two template paraphrases, human-written captions first where a clip has them
    EXPECT_GE(e.captions.size(), 2u) << e.file;
  }
  EXPECT_EQ(splits, (std::set<std::string>{"train", "test", "zeroshot", "cross"}));
  size_t with_segments = 0;
  for (const ManifestEntry& e : *entries) with_segments += e.segments.empty() ? 0 : 1;
  EXPECT_EQ(with_segments, 72u);
  EXPECT_EQ(skeletons.size(), 69u);
}

}  // namespace
}  // namespace anyrig
