// The plain-language benchmark's table and its checks (train/prompt_benchmark.h), on the
// committed table and on measured probes of known values.
#include "train/prompt_benchmark.h"

#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "tests/train/train_test_util.h"

namespace anyrig::train {
namespace {

using testing_support::ScopedTempDir;
using testing_support::SourceFile;

TEST(PromptTableTest, TheCommittedBenchmarkReads) {
  auto cases = ReadPromptTable(SourceFile("bench/plain_language/prompts.tsv"));
  ASSERT_TRUE(cases.ok()) << cases.status().message();
  EXPECT_GE(cases->size(), 60u);
  std::set<std::string> kinds, checks;
  for (const PromptCase& c : *cases) kinds.insert(c.rig_kind), checks.insert(c.check);
  EXPECT_EQ(kinds, (std::set<std::string>{"creature", "human"}));
  for (const char* c : {"speed", "hand_side", "foot_side", "turn_side", "turn_back", "sit", "crawl",
                        "lie", "jump", "kick", "still", "gallop_vs_idle", "walk_vs_run"}) {
    EXPECT_TRUE(checks.count(c)) << c;
  }
}

TEST(PromptTableTest, BadTablesNameTheFileAndLine) {
  ScopedTempDir dir;
  const std::string header = "id\trig_kind\tprompt\tcheck\tgroup\texpect\n";
  const struct {
    std::string text, message;
  } cases[] = {
      {"", "no header line"},
      {"id\tprompt\n", ":1: expected the header"},
      {header, "no prompts"},
      {header + "a\thuman\twaves\thand_side\t\tleft\nb\thuman\tjogs\tsped\tg\t1\n", ":3: unknown check 'sped'"},
      {header + "a\thuman\tjogs\tspeed\t\t1\n", ":2: check 'speed' needs a group"},
      {header + "a\tdog\twalks\tstill\t\tyes\n", ":2: rig_kind must be human or creature"},
      {header + "a\thuman\twaves\thand_side\t\tleft\na\thuman\twaves\tstill\t\tyes\n", ":3: empty or repeated id 'a'"},
      {header + "a\thuman\twaves\n", ":2: expected 6 tab-separated fields, found 3"},
  };
  for (const auto& c : cases) {
    const std::string path = dir.File("p.tsv");
    std::ofstream(path) << c.text;
    auto read = ReadPromptTable(path);
    ASSERT_FALSE(read.ok()) << c.text;
    EXPECT_NE(read.status().message().find(c.message), std::string::npos) << read.status().message();
    EXPECT_NE(read.status().message().find(path), std::string::npos) << read.status().message();
  }
}

PromptCase Case(const std::string& check, const std::string& group, const std::string& expect) {
  return {"id", "human", "prompt", check, group, expect, 0};
}

TEST(ScorePromptsTest, EachCheckDecidesOnWhatItMeasures) {
  std::vector<PromptCase> cases = {
      Case("hand_side", "", "left"),      Case("hand_side", "", "right"),
      Case("speed", "s", "1"),            Case("speed", "s", "2"),
      Case("speed", "s", "3"),            Case("turn_back", "", "yes"),
      Case("gallop_vs_idle", "g", "fast"), Case("gallop_vs_idle", "g", "slow"),
      Case("sit", "", "yes"),             Case("still", "", "yes"),
  };
  std::vector<PromptRun> runs(cases.size());
  for (size_t i = 0; i < runs.size(); ++i) runs[i].case_index = static_cast<int>(i), runs[i].rig = "r";
  runs[0].probe.left_hand_lift = 0.4, runs[0].probe.right_hand_lift = 0.1;   // passes: 4x
  runs[1].probe.left_hand_lift = 0.2, runs[1].probe.right_hand_lift = 0.3;   // fails: 1.5x
  runs[2].probe.root_speed = 0.2, runs[3].probe.root_speed = 0.6, runs[4].probe.root_speed = 0.5;
  runs[5].probe.heading_change = -170;
  runs[6].probe.joint_speed = 2.0, runs[7].probe.joint_speed = 0.5;          // 4x
  runs[8].probe.root_height_min = 0.8;                                       // not down enough
  runs[9].probe.root_speed = 0.01, runs[9].probe.joint_speed = 0.2;
  const auto v = ScorePrompts(cases, runs);
  ASSERT_EQ(v.size(), runs.size());
  const std::vector<bool> expected = {true, false, true, false, false, true, true, true, false, true};
  for (size_t i = 0; i < v.size(); ++i) {
    EXPECT_EQ(v[i].passed, expected[i]) << i << ": " << v[i].measured;
  }
  // Another seed is another group: a lone member of a group cannot pass.
  runs[3].seed = 1;
  const auto alone = ScorePrompts(cases, runs);
  EXPECT_FALSE(alone[3].passed);
  EXPECT_NE(alone[3].measured.find("no other member"), std::string::npos) << alone[3].measured;
  EXPECT_TRUE(alone[2].passed);  // 1 < 3 still holds
}

}  // namespace
}  // namespace anyrig::train
