// Runs the real `anyrig generate` and `anyrig train generator` with tiny models the binary
// trains: what it writes (the rig's names, fps, the length asked for), --prompts, and for every
// bad input a message naming it, a non-zero exit and no output file.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "skeleton/bvh.h"
#include "tests/app/tiny_model.h"

namespace anyrig {
namespace {

using testing_support::ExampleRigPath;
using testing_support::RunResult;
using testing_support::ScratchDir;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

class CmdGenerateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!testing_support::HaveTokenizerCommands()) {
      GTEST_SKIP() << "anyrig built without LibTorch, or no text encoder weights";
    }
  }
  RunResult Generate(std::vector<std::string> args) {
    std::vector<std::string> full = {"generate"};
    full.insert(full.end(), args.begin(), args.end());
    full.insert(full.end(), {"--model", testing_support::TinyGenerator(), "--tokenizer",
                             testing_support::TinyModel(0), "--threads", "1"});
    return dir_.Run(full);
  }
  ScratchDir dir_;
};

TEST_F(CmdGenerateTest, WritesTheRigAtItsFrameRateForTheSecondsAskedFor) {
  const std::string out = dir_.File("fox.bvh");
  const RunResult r = Generate({"--text", "a fox gallops", "--rig", ExampleRigPath("fox_walk.bvh"),
                                "--seconds", "3", "--seed", "2", "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto rig = ReadBvhFile(ExampleRigPath("fox_walk.bvh"));
  auto made = ReadBvhFile(out);
  ASSERT_TRUE(made.ok()) << made.status().message();
  EXPECT_EQ(made->skeleton.names, rig->skeleton.names);
  EXPECT_EQ(made->skeleton.channels, rig->skeleton.channels);
  EXPECT_NEAR(made->motion.fps, rig->motion.fps, 1e-3);
  EXPECT_NEAR(made->motion.num_frames, 3 * rig->motion.fps, 2);
  // the same seed gives the same file
  const std::string again = dir_.File("again.bvh");
  ASSERT_EQ(Generate({"--text", "a fox gallops", "--rig", ExampleRigPath("fox_walk.bvh"),
                      "--seconds", "3", "--seed", "2", "-o", again}).exit_code, 0);
  EXPECT_EQ(testing_support::Slurp(out), testing_support::Slurp(again));
}

TEST_F(CmdGenerateTest, PromptsFileMakesEveryLine) {
  const std::string prompts = dir_.File("prompts.txt");
  std::ofstream(prompts) << "# text | rig | seconds | output\n"
                         << "a person walks | " << ExampleRigPath("human_bandai_walk.bvh")
                         << " | 2 | " << dir_.File("a.bvh") << "\n\n"
                         << "a spider crawls | " << ExampleRigPath("spider_walk.bvh") << " |  | "
                         << dir_.File("b.bvh") << "\n";
  const RunResult r = Generate({"--prompts", prompts});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(ReadBvhFile(dir_.File("a.bvh")).ok());
  EXPECT_TRUE(ReadBvhFile(dir_.File("b.bvh")).ok());
}

TEST_F(CmdGenerateTest, BadInputsAreClearErrorsAndWriteNothing) {
  const std::string out = dir_.File("never.bvh");
  const std::string fox = ExampleRigPath("fox_walk.bvh");
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"--text", "", "--rig", fox, "-o", out}, "text is empty"},
      {{"--text", std::string(1200, 'x'), "--rig", fox, "-o", out}, "at most 1000"},
      {{"--text", "a fox", "--rig", dir_.File("missing.bvh"), "-o", out}, "cannot read the rig"},
      {{"--text", "a fox", "--rig", fox, "--seconds", "0", "-o", out}, "(0, 60]"},
      {{"--text", "a fox", "--rig", fox, "--seconds", "61", "-o", out}, "(0, 60]"},
      {{"--text", "a fox", "--rig", fox, "--seconds", "-2", "-o", out}, "(0, 60]"},
      {{"--text", "a fox", "--rig", fox, "--seconds", "abc", "-o", out}, "(0, 60]"},
      {{"--text", "a fox", "--rig", fox}, "needs --text, --rig and -o"},
      {{"--text", "a fox", "--rig", fox, "--cfg", "-1", "-o", out}, "--cfg"},
      {{"--text", "a fox", "--rig", fox, "--steps", "0", "-o", out}, "--steps"},
  };
  for (const Case& c : cases) {
    const RunResult r = Generate(c.args);
    EXPECT_NE(r.exit_code, 0) << c.message;
    EXPECT_TRUE(Contains(r.err, c.message)) << c.message << "\n" << r.err;
    EXPECT_FALSE(std::ifstream(out).good()) << c.message;
  }
  // a generator with a tokenizer it was not trained with
  const RunResult pair = dir_.Run({"generate", "--text", "a fox", "--rig", fox, "-o", out,
                                   "--model", testing_support::TinyGenerator(), "--tokenizer",
                                   testing_support::TinyModel(1), "--threads", "1"});
  EXPECT_NE(pair.exit_code, 0);
  EXPECT_TRUE(Contains(pair.err, "another tokenizer")) << pair.err;
  // a prompts file with a bad line names the line
  const std::string prompts = dir_.File("bad.txt");
  std::ofstream(prompts) << "a fox | " << fox << " | 3 | " << out << "\n"
                         << "a fox walks | " << fox << " | 3\n";
  const RunResult bad = Generate({"--prompts", prompts});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_TRUE(Contains(bad.err, prompts + ":2: expected 'text | rig.bvh | seconds | out.bvh'"))
      << bad.err;
  EXPECT_FALSE(std::ifstream(out).good());
  // a generator file that is not one
  const RunResult foreign = dir_.Run({"generate", "--text", "a fox", "--rig", fox, "-o", out,
                                      "--model", testing_support::TinyModel(0), "--tokenizer",
                                      testing_support::TinyModel(0), "--threads", "1"});
  EXPECT_NE(foreign.exit_code, 0);
  EXPECT_TRUE(Contains(foreign.err, "not an anyrig generator")) << foreign.err;
}

TEST_F(CmdGenerateTest, ModelInfoOfAGenerator) {
  const RunResult r = dir_.Run({"model", "info", testing_support::TinyGenerator()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "kind: generator")) << r.out;
  EXPECT_TRUE(Contains(r.out, "parameters_masked_transformer: ")) << r.out;
  EXPECT_TRUE(Contains(r.out, "6 x ")) << r.out;
}

}  // namespace
}  // namespace anyrig
