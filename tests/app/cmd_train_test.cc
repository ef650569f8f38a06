// Runs the real `anyrig train tokenizer` and `anyrig model info`: help, usage errors, a tiny
// training run and its resumption, the files and log it writes, and model sizes.
#include <gtest/gtest.h>

#include <regex>
#include <string>

#include "tests/app/tiny_model.h"

namespace anyrig {
namespace {

using testing_support::ExampleRigPath;
using testing_support::RunResult;
using testing_support::ScratchDir;
using testing_support::Slurp;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

const std::string kTiny = std::string(ANYRIG_SOURCE_DIR) + "/configs/tokenizer/tiny.yaml";

class CmdTrainTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!testing_support::HaveTokenizerCommands()) {
      GTEST_SKIP() << "anyrig built without LibTorch, or no text encoder weights";
    }
  }
  RunResult Run(const std::vector<std::string>& args) { return dir_.Run(args); }
  ScratchDir dir_;
};

TEST_F(CmdTrainTest, HelpListsEveryOptionWithItsDefault) {
  const RunResult r = Run({"train", "tokenizer", "--help"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(Contains(r.out, "usage: anyrig train tokenizer --config C --out DIR")) << r.out;
  for (const char* option :
       {"--config", "--out", "--steps", "--batch", "--seed", "--resume", "--init-from", "--threads",
        "--manifest", "--data", "--cache", "--profiles", "--max-minutes", "--validation-split",
        "--half", "--quiet"}) {
    EXPECT_TRUE(Contains(r.out, option)) << option;
  }
  EXPECT_TRUE(Contains(r.out, "(default 2)")) << r.out;  // threads
  EXPECT_TRUE(Contains(r.out, "manifest.jsonl")) << r.out;
  EXPECT_EQ(Run({"train"}).exit_code, 2);
  const RunResult other = Run({"train", "vae"});
  EXPECT_EQ(other.exit_code, 2);
  EXPECT_TRUE(Contains(other.err, "unknown model 'vae'")) << other.err;
}

TEST_F(CmdTrainTest, UsageErrorsExitTwoAndCreateNothing) {
  const std::string out = dir_.File("run");
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"train", "tokenizer", "--out", out}, "--config and --out are required"},
      {{"train", "tokenizer", "--config", kTiny, "--out", out, "--steps", "-1"},
       "--steps needs an integer >= 0, got '-1'"},
      {{"train", "tokenizer", "--config", kTiny, "--out", out, "--bogus"},
       "unknown option '--bogus'"},
  };
  for (const Case& c : cases) {
    const RunResult r = Run(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.message;
    EXPECT_TRUE(Contains(r.err, c.message)) << r.err;
  }
  EXPECT_TRUE(dir_.Entries().empty());
}

TEST_F(CmdTrainTest, TrainsWritesALogAndResumes) {
  const std::string data = dir_.File("data"), out = dir_.File("run");
  std::system(("mkdir -p '" + data + "' && cp '" + ExampleRigPath("snake_walk.bvh") + "' '" +
               ExampleRigPath("human_accad_walk.bvh") + "' '" + data + "/'")
                  .c_str());
  const RunResult r = Run({"train", "tokenizer", "--config", kTiny, "--data", data, "--out", out,
                           "--steps", "2", "--threads", "1", "--validation-split", "none"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(dir_.Entries("run"),
            (std::vector<std::string>{"checkpoint.h5", "corpus.h5", "model.h5", "train.log"}));
  // Progress on stderr (no --quiet), the same lines in the log.
  EXPECT_TRUE(Contains(r.err, "step 2/2 loss ")) << r.err;
  const std::string log = Slurp(out + "/train.log");
  EXPECT_TRUE(Contains(log, "command: train tokenizer --config " + kTiny)) << log;
  EXPECT_TRUE(Contains(log, "train tokenizer: config tiny, 39632 parameters, 2 training clips"))
      << log;
  EXPECT_TRUE(Contains(log, "step 1/2 loss ")) << log;
  EXPECT_TRUE(Contains(log, "done: step 2, model " + out + "/model.h5")) << log;
  // Resuming a finished run: nothing left to do, the log grows.
  const RunResult again = Run({"train", "tokenizer", "--config", kTiny, "--data", data, "--out",
                               out, "--resume", "--steps", "2", "--threads", "1", "--quiet"});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(again.err, "");  // --quiet
  const std::string log2 = Slurp(out + "/train.log");
  EXPECT_TRUE(Contains(log2, "steps 2 -> 2, seed 0, threads 1, resumed")) << log2;
  EXPECT_EQ(std::count(log2.begin(), log2.end(), '\n') > std::count(log.begin(), log.end(), '\n'),
            true);
  // model info on the trained model: the same size as its config, and its hash.
  const RunResult info = Run({"model", "info", out + "/model.h5"});
  ASSERT_EQ(info.exit_code, 0) << info.err;
  EXPECT_TRUE(Contains(info.out, "parameters: 39632")) << info.out;
  EXPECT_TRUE(std::regex_search(info.out, std::regex("hash: [0-9a-f]{16}\n"))) << info.out;
  // model average: the checkpoint and the model of the run make one model; one file, or a
  // file that is no model, is an error that writes nothing.
  const std::string mean = dir_.File("mean.h5");
  const RunResult avg =
      Run({"model", "average", out + "/checkpoint.h5", out + "/model.h5", "-o", mean});
  ASSERT_EQ(avg.exit_code, 0) << avg.err;
  EXPECT_TRUE(Contains(avg.err, "wrote " + mean + " (mean of steps 2 ")) << avg.err;
  const RunResult mean_info = Run({"model", "info", mean});
  EXPECT_EQ(mean_info.exit_code, 0) << mean_info.err;
  EXPECT_TRUE(Contains(mean_info.out, "parameters: 39632")) << mean_info.out;
  const std::string none = dir_.File("none.h5");
  EXPECT_EQ(Run({"model", "average", out + "/model.h5", "-o", none}).exit_code, 2);
  const RunResult bad = Run({"model", "average", out + "/model.h5", out + "/train.log", "-o", none});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_TRUE(Contains(bad.err, out + "/train.log")) << bad.err;
  EXPECT_FALSE(std::ifstream(none).good());
  // A model trained on other data (other feature statistics) names both files.
  const std::string other = dir_.File("other"), snake = dir_.File("snake");
  std::system(
      ("mkdir -p '" + snake + "' && cp '" + ExampleRigPath("snake_walk.bvh") + "' '" + snake + "/'")
          .c_str());
  ASSERT_EQ(Run({"train", "tokenizer", "--config", kTiny, "--data", snake, "--out", other,
                 "--steps", "0", "--threads", "1", "--validation-split", "none", "--quiet"})
                .exit_code,
            0);
  const RunResult mixed = Run({"model", "average", other + "/model.h5", out + "/model.h5", "-o", none});
  EXPECT_EQ(mixed.exit_code, 1);
  EXPECT_TRUE(Contains(mixed.err, other + "/model.h5 does not mix with " + out +
                                      "/model.h5: other feature statistics"))
      << mixed.err;
  EXPECT_FALSE(std::ifstream(none).good());
}

TEST_F(CmdTrainTest, TrainingErrorsExitOneAndAreLogged) {
  const std::string empty = dir_.File("empty"), out = dir_.File("run");
  std::system(("mkdir -p '" + empty + "'").c_str());
  const RunResult r =
      Run({"train", "tokenizer", "--config", kTiny, "--data", empty, "--out", out, "--quiet"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(Contains(r.err, empty + ": no .bvh file")) << r.err;
  EXPECT_TRUE(Contains(Slurp(out + "/train.log"), "error: " + empty)) << Slurp(out + "/train.log");
  // A config with a typo names the file, the line and the key.
  const std::string config = dir_.File("typo.yaml");
  std::ofstream(config) << "name: typo\nmodel:\n  widht: 16\n";
  const RunResult typo =
      Run({"train", "tokenizer", "--config", config, "--data", empty, "--out", out, "--quiet"});
  EXPECT_EQ(typo.exit_code, 1);
  EXPECT_TRUE(Contains(typo.err, config + ":3: model.widht: unknown key")) << typo.err;
  // --init-from a file that is no model.
  const std::string data = dir_.File("data");
  std::system(
      ("mkdir -p '" + data + "' && cp '" + ExampleRigPath("snake_walk.bvh") + "' '" + data + "/'")
          .c_str());
  const RunResult init = Run({"train", "tokenizer", "--config", kTiny, "--data", data, "--out", out,
                              "--init-from", config, "--quiet", "--steps", "0"});
  EXPECT_EQ(init.exit_code, 1);
  EXPECT_TRUE(Contains(init.err, config)) << init.err;
}

TEST_F(CmdTrainTest, ModelInfoOfTheConfigs) {
  const RunResult tiny = Run({"model", "info", kTiny, "--frames", "16", "--joints", "100"});
  ASSERT_EQ(tiny.exit_code, 0) << tiny.err;
  EXPECT_TRUE(Contains(tiny.out, "config: tiny\n")) << tiny.out;
  EXPECT_TRUE(Contains(tiny.out, "bottleneck: rvq\n"));
  EXPECT_TRUE(Contains(tiny.out, "width: 16\n"));
  // Counted by hand for d = 16, FF 32, 1 + 1 blocks, latent 16, text 512, 8 frequencies:
  // blocks 2 x 5041, modulations 2 x 11680, encoder input 704, to latent 272, convolutions
  // 2 x 2080, decoder input 544, head 510.
  EXPECT_TRUE(Contains(tiny.out, "parameters: 39632\n")) << tiny.out;
  EXPECT_TRUE(Contains(tiny.out, "(16 frames, 100 joints)")) << tiny.out;
  EXPECT_FALSE(Contains(tiny.out, "hash:"));
  EXPECT_EQ(Run({"model", "info"}).exit_code, 2);
  const RunResult missing = Run({"model", "info", dir_.File("none.h5")});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_TRUE(Contains(missing.err, dir_.File("none.h5"))) << missing.err;
  const std::string bad = dir_.File("bad.yaml");
  std::ofstream(bad) << "model:\n  heads: 3\n";
  const RunResult invalid = Run({"model", "info", bad});
  EXPECT_EQ(invalid.exit_code, 1);
  EXPECT_TRUE(Contains(invalid.err, bad + ": model.heads")) << invalid.err;
}

}  // namespace
}  // namespace anyrig
