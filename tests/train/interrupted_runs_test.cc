// Crash safety with real processes killed by SIGKILL midway: `anyrig train tokenizer` (a
// checkpoint every step) and `anyrig tokenize --manifest` (progress saved after every clip).
// After the kill no output file is half-written (the model and the token file do not exist,
// no temporary file survives the next run), the last checkpoint or progress file loads, and
// --resume ends with exactly what an uninterrupted run gives.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "pipeline/tokens_file.h"
#include "tests/train/child_process.h"
#include "tests/train/train_test_util.h"

namespace anyrig::train {
namespace {

using testing_support::KillWhen;
using testing_support::ScopedTempDir;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// Starts `anyrig ARGS` (shell-quoted) in the background, its output discarded.
pid_t Start(const std::string& args) {
  return testing_support::StartAnyrig(args + " > /dev/null 2>&1");
}

int RunAnyrig(const std::string& args) {
  return testing_support::RunAnyrigToEnd(args + " > /dev/null 2>&1");
}

std::vector<std::string> Temporaries(const std::string& folder) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(folder)) {
    if (Contains(e.path().filename().string(), ".tmp")) out.push_back(e.path().filename().string());
  }
  return out;
}

TEST(InterruptedRuns, AKilledTrainingResumesFromItsLastCheckpointToTheSameModel) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  ScopedTempDir dir;
  testing_support::CopyExamples(dir.File("data"), {"fox_walk.bvh", "human_cmu_walk.bvh"});
  // the tiny config with a checkpoint after every step
  std::string yaml = testing_support::ReadText(testing_support::TinyConfigPath());
  const size_t train = yaml.find("\ntrain:\n");
  ASSERT_NE(train, std::string::npos);
  yaml.insert(train + 8, "  checkpoint_minutes: 0\n");
  testing_support::WriteText(dir.File("tiny.yaml"), yaml);
  auto args = [&](const std::string& out) {
    return "train tokenizer --config '" + dir.File("tiny.yaml") + "' --data '" + dir.File("data") +
           "' --out '" + dir.File(out) + "' --steps 60 --threads 1 --quiet --seed 4";
  };
  ASSERT_EQ(RunAnyrig(args("straight")), 0);
  const std::string log = dir.File("killed/train.log");
  const pid_t pid = Start(args("killed"));
  ASSERT_TRUE(KillWhen(pid, [&] { return Contains(testing_support::ReadText(log), "checkpoint step 20 "); }))
      << "the run ended or never checkpointed: " << testing_support::ReadText(log);
  EXPECT_FALSE(std::filesystem::exists(dir.File("killed/model.h5")));  // written at the end only
  tokenizer::TrainingState state;
  auto checkpoint = tokenizer::LoadTokenizerModel(dir.File("killed/checkpoint.h5"), &state);
  ASSERT_TRUE(checkpoint.ok()) << checkpoint.status().message();
  EXPECT_GE(state.step, 20);
  EXPECT_LT(state.step, 60);
  ASSERT_EQ(RunAnyrig(args("killed") + " --resume"), 0) << testing_support::ReadText(log);
  EXPECT_EQ(Temporaries(dir.File("killed")), std::vector<std::string>{});
  auto a = testing_support::LoadModel(dir.File("straight/model.h5"));
  auto b = testing_support::LoadModel(dir.File("killed/model.h5"));
  ASSERT_TRUE(a && b);
  EXPECT_EQ(testing_support::DifferentTensors(*a, *b), std::vector<std::string>{});
}

TEST(InterruptedRuns, AKilledManifestTokenizationResumesToTheSameFile) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const std::string manifest = DefaultManifest();
  if (!std::filesystem::exists(manifest)) GTEST_SKIP() << "no shared data at " << manifest;
  ScopedTempDir dir;
  testing_support::CopyExamples(dir.File("data"), {"fox_walk.bvh", "human_cmu_walk.bvh"});
  ASSERT_EQ(RunAnyrig("train tokenizer --config '" + testing_support::TinyConfigPath() + "' --data '" +
                dir.File("data") + "' --out '" + dir.File("model") +
                "' --steps 1 --threads 1 --quiet"), 0);
  // 30 creature clips of the shared corpus, by absolute path
  std::ifstream in(manifest);
  std::ofstream m(dir.File("clips.jsonl"));
  const std::string root = std::filesystem::path(manifest).parent_path().string() + "/";
  int n = 0;
  for (std::string line; std::getline(in, line) && n < 30;) {
    if (!Contains(line, "quaternius/") || !Contains(line, "\"split\": \"train\"")) continue;
    const size_t at = line.find("\"file\": \"") + 9;
    m << line.substr(0, at) << root << line.substr(at) << "\n";
    ++n;
  }
  m.close();
  auto args = [&](const std::string& out) {
    return "tokenize --manifest '" + dir.File("clips.jsonl") + "' --split train --model '" +
           dir.File("model/model.h5") + "' --threads 1 --save-every 0 -o '" + dir.File(out) + "'";
  };
  ASSERT_EQ(RunAnyrig(args("straight.h5")), 0);
  const std::string partial = dir.File("killed.h5.partial");
  const pid_t pid = Start(args("killed.h5"));
  ASSERT_TRUE(KillWhen(pid, [&] { return std::filesystem::exists(partial); }))
      << "the run ended before it saved progress";
  EXPECT_FALSE(std::filesystem::exists(dir.File("killed.h5")));
  auto progress = pipeline::ReadTokensFile(partial);
  ASSERT_TRUE(progress.ok()) << progress.status().message();
  EXPECT_GE(progress->clips.size(), 1u);
  EXPECT_LT(progress->clips.size(), 30u);
  ASSERT_EQ(RunAnyrig(args("killed.h5") + " --resume"), 0);
  EXPECT_FALSE(std::filesystem::exists(partial));
  EXPECT_EQ(Temporaries(dir.path()), std::vector<std::string>{});
  auto a = pipeline::ReadTokensFile(dir.File("straight.h5"));
  auto b = pipeline::ReadTokensFile(dir.File("killed.h5"));
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->clips.size(), b->clips.size());
  for (size_t i = 0; i < a->clips.size(); ++i) {
    EXPECT_EQ(a->clips[i].source, b->clips[i].source);
    EXPECT_TRUE(torch::equal(a->clips[i].tokens, b->clips[i].tokens)) << a->clips[i].source;
  }
}

}  // namespace
}  // namespace anyrig::train
