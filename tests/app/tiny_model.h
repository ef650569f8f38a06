// Test helper of the tokenizer CLI tests: a scratch folder, `anyrig` runs with quoted
// arguments, and tiny tokenizer models trained by the real binary (configs/tokenizer/tiny.yaml,
// two example clips, 2 steps), made once per test process.
#pragma once

#include <dirent.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "tests/app/run_anyrig.h"

namespace anyrig::testing_support {

inline std::string ExampleRigPath(const std::string& name) {
  return std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs/" + name;
}

inline std::string Quote(const std::vector<std::string>& args) {
  std::string quoted;
  for (const std::string& a : args) quoted += " '" + a + "'";
  return quoted;
}

// A fresh folder, removed with its contents.
class ScratchDir {
 public:
  ScratchDir() {
    char templ[] = "/tmp/anyrig_cli_XXXXXX";
    if (mkdtemp(templ) != nullptr) path_ = templ;
  }
  ~ScratchDir() {
    if (!path_.empty()) std::system(("rm -rf '" + path_ + "'").c_str());
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }
  RunResult Run(const std::vector<std::string>& args) const {
    return RunAnyrig(Quote(args), path_);
  }
  // Entries of `sub` (default: the folder itself), sorted.
  std::vector<std::string> Entries(const std::string& sub = "") const {
    std::vector<std::string> out;
    DIR* d = opendir((sub.empty() ? path_ : path_ + "/" + sub).c_str());
    if (d == nullptr) return out;
    while (dirent* e = readdir(d)) {
      const std::string n = e->d_name;
      if (n != "." && n != "..") out.push_back(n);
    }
    closedir(d);
    std::sort(out.begin(), out.end());
    return out;
  }

 private:
  std::string path_;
};

// True when this `anyrig` has the LibTorch subcommands (train, tokenize, ...).
inline bool HaveTokenizerCommands() {
  static const bool have = [] {
    ScratchDir d;
    const RunResult r = d.Run({"--help"});
    return r.out.find("\n  tokenize ") != std::string::npos &&
           access(
               (std::string(ANYRIG_SOURCE_DIR) + "/third_party/npm/use-lite/use_lite.h5").c_str(),
               R_OK) == 0;
  }();
  return have;
}

// model.h5 of `anyrig train tokenizer` with the tiny config on the fox and the CMU walk, 2
// steps, seed `seed`; trained once per process and seed, in a folder kept until exit.
inline std::string TinyModel(int seed = 0) {
  static ScratchDir models_dir;  // removed at exit; the tests of one process share the models
  const ScratchDir* dir = &models_dir;
  static std::map<int, std::string> models;
  if (models.count(seed)) return models[seed];
  const std::string data = dir->File("data");
  std::system(("mkdir -p '" + data + "' && cp '" + ExampleRigPath("fox_walk.bvh") + "' '" +
               ExampleRigPath("human_cmu_walk.bvh") + "' '" + data + "/'")
                  .c_str());
  const std::string out = dir->File("model" + std::to_string(seed));
  const RunResult r =
      dir->Run({"train", "tokenizer", "--config",
                std::string(ANYRIG_SOURCE_DIR) + "/configs/tokenizer/tiny.yaml", "--data", data,
                "--out", out, "--steps", "2", "--seed", std::to_string(seed), "--threads", "1",
                "--validation-split", "none", "--quiet"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  models[seed] = out + "/model.h5";
  return models[seed];
}

// model.h5 of `anyrig train generator` with the tiny config, 2 steps, on the tokens of
// TinyModel(0), from a captioned manifest of the fox and the CMU walk; once per process.
inline std::string TinyGenerator() {
  static ScratchDir dir;
  static std::string model;
  if (!model.empty()) return model;
  const std::string data = dir.File("data");
  std::system(("mkdir -p '" + data + "' && cp '" + ExampleRigPath("fox_walk.bvh") + "' '" +
               ExampleRigPath("human_cmu_walk.bvh") + "' '" + data + "/'")
                  .c_str());
  std::ofstream(data + "/manifest.jsonl")
      << R"({"file": "fox_walk.bvh", "species": "fox", "family": "quadruped", "captions": ["a fox walks"], "split": "train"})"
      << "\n"
      << R"({"file": "human_cmu_walk.bvh", "species": "human", "family": "human", "captions": ["a man walks"], "split": "train"})"
      << "\n";
  const RunResult r = dir.Run(
      {"train", "generator", "--config",
       std::string(ANYRIG_SOURCE_DIR) + "/configs/generator/tiny.yaml", "--tokenizer",
       TinyModel(0), "--manifest", data + "/manifest.jsonl", "--out", dir.File("gen"), "--steps",
       "2", "--threads", "1", "--validation-split", "none", "--quiet"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  model = dir.File("gen/model.h5");
  return model;
}

}  // namespace anyrig::testing_support
