// Test helpers of tests/train and tests/pipeline: the real sentence encoder (tests are skipped
// without its weights, which scripts/prepare-text-encoder.sh makes), the corpus of
// examples/rigs, a tiny model on it, folders of example clips, and a reader for train.log lines.
#pragma once

#include <ATen/CPUGeneratorImpl.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "tests/tokenizer/tokenizer_test_util.h"
#include "text/sentence_encoder.h"
#include "tokenizer/model.h"
#include "train/corpus.h"
#include "train/sampler.h"

namespace anyrig::testing_support {

inline bool HaveTextEncoder() { return std::filesystem::exists(text::DefaultWeightsPath()); }

#define ANYRIG_REQUIRE_TEXT_ENCODER()                                                       \
  do {                                                                                      \
    if (!::anyrig::testing_support::HaveTextEncoder()) {                                    \
      GTEST_SKIP() << "no text encoder weights at " << ::anyrig::text::DefaultWeightsPath() \
                   << " (scripts/prepare-text-encoder.sh makes them)";                      \
    }                                                                                       \
  } while (0)

// One encoder per process (loading takes a moment); one LibTorch thread, since the tests
// share the machine and must give the same numbers every time.
inline text::SentenceEncoder* Encoder() {
  static std::unique_ptr<text::SentenceEncoder> encoder = []() {
    text::SetTorchThreads(1);
    auto loaded = text::SentenceEncoder::Load(text::DefaultWeightsPath());
    EXPECT_TRUE(loaded.ok()) << loaded.status().message();
    return loaded.ok() ? std::move(loaded).value() : nullptr;
  }();
  return encoder.get();
}

// Every clip of examples/rigs at the tiny config's data settings.
inline const train::Corpus& ExampleCorpus() {
  static const train::Corpus corpus = [] {
    train::CorpusOptions o;
    o.folder = SourceFile("examples/rigs");
    o.verbose = false;
    auto c = train::LoadCorpus(o, TinyConfig().data, Encoder());
    EXPECT_TRUE(c.ok()) << c.status().message();
    return c.ok() ? *c : train::Corpus{};
  }();
  return corpus;
}

inline std::vector<int> AllClips(const train::Corpus& corpus) {
  std::vector<int> all;
  for (size_t i = 0; i < corpus.clips.size(); ++i) all.push_back(static_cast<int>(i));
  return all;
}

inline const FeatureStats& ExampleStats() {
  static const FeatureStats stats = [] {
    auto s = train::ComputeCorpusStats(ExampleCorpus(), AllClips(ExampleCorpus()));
    EXPECT_TRUE(s.ok()) << s.status().message();
    return s.ok() ? *s : FeatureStats{};
  }();
  return stats;
}

inline int ClipIndex(const train::Corpus& corpus, const std::string& file) {
  for (size_t i = 0; i < corpus.clips.size(); ++i) {
    if (corpus.clips[i].file == file) return static_cast<int>(i);
  }
  ADD_FAILURE() << "no clip " << file;
  return 0;
}

inline tokenizer::RigTensors CorpusRigTensors(const train::Corpus& corpus, int rig,
                                              const FeatureStats& stats) {
  auto t = pipeline::MakeRigTensors(corpus.rigs.at(rig), stats, 512);
  EXPECT_TRUE(t.ok()) << t.status().message();
  return t.ok() ? *t : tokenizer::RigTensors{};
}

// A fresh tiny model whose codebooks were initialised from latents of the example corpus, so
// that its tokens vary, saved to `path`.
inline void MakeModelFile(const tokenizer::TokenizerConfig& config, const std::string& path,
                          uint64_t seed = 0) {
  tokenizer::TokenizerModel model(config, ExampleStats(), seed);
  if (config.bottleneck.kind == "rvq") {
    torch::NoGradGuard no_grad;
    const train::Corpus& corpus = ExampleCorpus();
    train::WindowSampler sampler(corpus, AllClips(corpus), config.data,
                                 config.bottleneck.downsample);
    std::vector<torch::Tensor> latents;
    for (const train::SubBatch& sb : sampler.Fixed(10)) {
      const auto rig = CorpusRigTensors(corpus, sb.rig, model.stats());
      const auto z = model.network->Encode(model.NormalizeInput(sb.features, rig), rig).latent;
      latents.push_back(z.reshape({-1, z.size(2)}));
    }
    auto q = model.network->quantizer();
    auto r = q->forward(torch::cat(latents), config.bottleneck.layers, true);
    q->ApplyUpdate(r.statistics, at::make_generator<at::CPUGeneratorImpl>(seed));
  }
  const Status s = tokenizer::SaveTokenizerModel(path, model);
  ASSERT_TRUE(s.ok()) << s.message();
}

// A folder holding copies of examples/rigs/NAMES.
inline void CopyExamples(const std::string& folder, const std::vector<std::string>& names) {
  std::filesystem::create_directories(folder);
  for (const std::string& n : names) {
    std::filesystem::copy_file(ExampleRig(n), folder + "/" + n,
                               std::filesystem::copy_options::overwrite_existing);
  }
}

// "step K/N loss X" lines of a training log: (K, X) in order.
inline std::vector<std::pair<int, double>> LoggedLosses(const std::string& log) {
  std::vector<std::pair<int, double>> out;
  const std::regex line(R"(^step (\d+)/(\d+) loss ([-+0-9.eE]+|nan|inf))");
  std::istringstream in(log);
  std::string l;
  while (std::getline(in, l)) {
    std::smatch m;
    if (std::regex_search(l, m, line)) out.push_back({std::stoi(m[1]), std::stod(m[3])});
  }
  return out;
}

// Every parameter and buffer of a model, by name.
inline std::map<std::string, torch::Tensor> ModelTensors(const tokenizer::TokenizerModel& m) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& p : m.network->named_parameters()) out[p.key()] = p.value();
  for (const auto& b : m.network->named_buffers()) out[b.key()] = b.value();
  return out;
}

// Names of the tensors that differ between two models of one config (empty: identical).
inline std::vector<std::string> DifferentTensors(const tokenizer::TokenizerModel& a,
                                                 const tokenizer::TokenizerModel& b) {
  std::vector<std::string> out;
  const auto ta = ModelTensors(a), tb = ModelTensors(b);
  for (const auto& [name, t] : ta) {
    if (!tb.count(name) || !torch::equal(tb.at(name), t)) out.push_back(name);
  }
  return out;
}

inline std::unique_ptr<tokenizer::TokenizerModel> LoadModel(const std::string& path) {
  auto m = tokenizer::LoadTokenizerModel(path);
  EXPECT_TRUE(m.ok()) << m.status().message();
  return m.ok() ? std::move(m).value() : nullptr;
}

}  // namespace anyrig::testing_support
