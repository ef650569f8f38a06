// Test helpers of tests/tokenizer and tests/train: a scoped temporary folder, the tiny
// config, synthetic rigs (chains and trees of any size) and the example clips of
// examples/rigs in canonical form, with feature statistics computed from them.
#pragma once

#include <gtest/gtest.h>
#include <torch/torch.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "skeleton/bvh.h"
#include "skeleton/feature_path.h"
#include "skeleton/feature_stats.h"
#include "skeleton/features.h"
#include "skeleton/resample.h"
#include "skeleton/rig_profile.h"
#include "tokenizer/config.h"
#include "tokenizer/rig_tensors.h"

namespace anyrig::testing_support {

// One LibTorch thread in every test: the machine is shared (a training run may hold both
// cores), an oversubscribed thread pool is slower than one thread, and one thread gives the
// same numbers every time.
inline const bool kOneTorchThread = [] {
  torch::set_num_threads(1);
  return true;
}();

// A fresh folder under the gtest temp dir, removed with everything in it.
class ScopedTempDir {
 public:
  ScopedTempDir() {
    std::string root = ::testing::TempDir();
    if (!root.empty() && root.back() == '/') root.pop_back();
    std::string templ = root + "/anyrig_test_XXXXXX";
    std::vector<char> buffer(templ.begin(), templ.end());
    buffer.push_back('\0');
    if (mkdtemp(buffer.data()) == nullptr) {
      ADD_FAILURE() << "mkdtemp failed for " << templ;
      return;
    }
    path_ = buffer.data();
  }
  ~ScopedTempDir() {
    if (!path_.empty()) {
      std::error_code ignored;
      std::filesystem::remove_all(path_, ignored);
    }
  }
  ScopedTempDir(const ScopedTempDir&) = delete;
  ScopedTempDir& operator=(const ScopedTempDir&) = delete;

  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }
  // Names of the entries of the folder, sorted.
  std::vector<std::string> Entries() const {
    std::vector<std::string> out;
    for (const auto& e : std::filesystem::directory_iterator(path_)) {
      out.push_back(e.path().filename().string());
    }
    std::sort(out.begin(), out.end());
    return out;
  }

 private:
  std::string path_;
};

inline std::string SourceFile(const std::string& relative) {
  return std::string(ANYRIG_SOURCE_DIR) + "/" + relative;
}
inline std::string TinyConfigPath() { return SourceFile("configs/tokenizer/tiny.yaml"); }
inline std::string ExampleRig(const std::string& name) {
  return SourceFile("examples/rigs/" + name);
}

inline tokenizer::TokenizerConfig TinyConfig() {
  auto config = tokenizer::LoadTokenizerConfig(TinyConfigPath());
  EXPECT_TRUE(config.ok()) << config.status().message();
  return config.ok() ? *config : tokenizer::TokenizerConfig{};
}

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

inline void WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// ---- Synthetic rigs.

enum class RigShape { kChain, kTree };

// J joints: a chain (parent j - 1) or a binary tree (parent (j - 1) / 2), bones of random
// length along random directions (seeded), every 3rd joint with position channels.
inline Skeleton SyntheticSkeleton(int joints, RigShape shape, uint64_t seed = 7) {
  torch::manual_seed(seed);
  const torch::Tensor offsets = torch::randn({joints, 3}, torch::kDouble) * 0.1;
  Skeleton s;
  for (int j = 0; j < joints; ++j) {
    s.names.push_back("joint" + std::to_string(j));
    s.parents.push_back(j == 0 ? -1 : shape == RigShape::kChain ? j - 1 : (j - 1) / 2);
    s.offsets.emplace_back(j == 0 ? 0.0 : offsets[j][0].item<double>(),
                           j == 0 ? 0.5 : offsets[j][1].item<double>(),
                           j == 0 ? 0.0 : offsets[j][2].item<double>());
    std::vector<Channel> ch;
    if (j == 0 || j % 3 == 0) ch = {Channel::kXposition, Channel::kYposition, Channel::kZposition};
    ch.insert(ch.end(), {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation});
    s.channels.push_back(ch);
  }
  return s;
}

// The network's view of `skeleton`: edges and static features from skeleton/features.h, the
// static input scaled to unit size, text embeddings random unit vectors (the network only
// needs some per-joint vector there; the real encoder is used in tests/train).
inline tokenizer::RigTensors SyntheticRigTensors(const Skeleton& skeleton, int text_dim,
                                                 uint64_t seed = 11) {
  const StaticFeatures s = ComputeStaticFeatures(skeleton);
  const int J = skeleton.num_joints();
  std::vector<double> offsets, input;
  std::vector<bool> animated(J, false);
  for (int j = 0; j < J; ++j) {
    for (int a = 0; a < 3; ++a) offsets.push_back(skeleton.offsets[j][a]);
    for (int a = 0; a < 3; ++a) input.push_back(s.global_position[j * 3 + a] * 3.0);
    for (int a = 0; a < 3; ++a) input.push_back(s.local_offset[j * 3 + a] * 10.0);
    animated[j] = j > 0 && skeleton.HasPositionChannels(j);
  }
  torch::manual_seed(seed);
  const torch::Tensor t = torch::nn::functional::normalize(
      torch::randn({J, text_dim}), torch::nn::functional::NormalizeFuncOptions().dim(-1));
  std::vector<float> text(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
  return tokenizer::MakeRigTensors(skeleton.parents, offsets, animated, s.edge_source,
                                   s.edge_target, s.edge_features, input, text, text_dim);
}

// ---- Example clips in canonical form (skeleton/ only).

inline const std::vector<RigProfile>& Profiles() {
  static const std::vector<RigProfile> profiles = [] {
    auto p = LoadRigProfiles(SourceFile("configs/rigs"));
    EXPECT_TRUE(p.ok()) << p.status().message();
    return p.ok() ? *p : std::vector<RigProfile>{};
  }();
  return profiles;
}

inline RigProfile ProfileFor(const Skeleton& skeleton) {
  const RigProfile* p = FindRigProfile(Profiles(), skeleton);
  return p != nullptr ? *p : DefaultRigProfile();
}

// examples/rigs/NAME at `fps` (0: as stored), through EncodeClip.
inline FeatureClip ExampleClip(const std::string& name, double fps = 20) {
  auto bvh = ReadBvhFile(ExampleRig(name));
  EXPECT_TRUE(bvh.ok()) << bvh.status().message();
  if (!bvh.ok()) return {};
  Motion motion = bvh->motion;
  if (fps > 0) {
    auto resampled = ResampleMotion(motion, fps);
    EXPECT_TRUE(resampled.ok());
    motion = *resampled;
  }
  auto clip = EncodeClip(bvh->skeleton, motion, ProfileFor(bvh->skeleton), name);
  EXPECT_TRUE(clip.ok()) << clip.status().message();
  return clip.ok() ? *clip : FeatureClip{};
}

// Which canonical joints carry t (as pipeline::PrepareRig decides it).
inline std::vector<bool> AnimatedJoints(const Skeleton& canonical) {
  std::vector<bool> animated(canonical.num_joints(), false);
  for (int j = 1; j < canonical.num_joints(); ++j) animated[j] = canonical.HasPositionChannels(j);
  return animated;
}

inline FeatureStats StatsOf(const std::vector<const FeatureClip*>& clips) {
  FeatureStatsAccumulator acc;
  for (const FeatureClip* c : clips) {
    EXPECT_TRUE(acc.AddClip(c->features, AnimatedJoints(c->rig.skeleton)).ok());
    acc.AddRig(ComputeStaticFeatures(c->rig.skeleton));
  }
  return acc.Finish();
}

// The network's view of an example clip's canonical rig, normalised with `stats`; the text
// embeddings are random unit vectors (see SyntheticRigTensors).
inline tokenizer::RigTensors ClipRigTensors(const FeatureClip& clip, const FeatureStats& stats,
                                            int text_dim) {
  const Skeleton& skeleton = clip.rig.skeleton;
  const StaticFeatures s = ComputeStaticFeatures(skeleton);
  auto input = NormalizedStaticInput(stats, s);
  EXPECT_TRUE(input.ok()) << input.status().message();
  std::vector<double> offsets;
  for (const auto& o : skeleton.offsets) offsets.insert(offsets.end(), {o.x(), o.y(), o.z()});
  const int J = skeleton.num_joints();
  torch::manual_seed(5);
  const torch::Tensor t = torch::randn({J, text_dim});
  std::vector<float> text(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
  return tokenizer::MakeRigTensors(
      skeleton.parents, offsets, AnimatedJoints(skeleton), s.edge_source, s.edge_target,
      s.edge_features, input.ok() ? *input : std::vector<double>(J * 6, 0.0), text, text_dim);
}

// Features [T, J, D] of a FrameJointArray as a float tensor.
inline torch::Tensor ToTensor(const FrameJointArray& f) {
  std::vector<float> v(f.values.begin(), f.values.end());
  return torch::tensor(v).view({f.num_frames, f.num_joints, f.dim});
}

}  // namespace anyrig::testing_support
