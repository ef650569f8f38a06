#include "skeleton/feature_path.h"

#include <chrono>
#include <cstdio>
#include <dirent.h>
#include <map>

#include <gtest/gtest.h>

#include "skeleton/bvh.h"
#include "skeleton/manifest.h"

namespace anyrig {
namespace {

const std::vector<RigProfile>& Profiles() {
  static const std::vector<RigProfile> profiles = [] {
    auto p = LoadRigProfiles(std::string(ANYRIG_SOURCE_DIR) + "/configs/rigs");
    EXPECT_TRUE(p.ok()) << p.status().message();
    return p.ok() ? *p : std::vector<RigProfile>{};
  }();
  return profiles;
}

// The profile named like the manifest's skeleton where it accepts the rig (CMU's two namings
// have a profile each), else the best match, else the default; as pipeline::ChooseRigProfile
// chooses.
RigProfile ProfileFor(const Skeleton& skeleton, const std::string& name = "") {
  const RigProfile* p = name.empty() ? nullptr : FindRigProfileByName(Profiles(), name);
  if (p != nullptr && !p->Matches(skeleton)) p = nullptr;
  if (p == nullptr) p = FindRigProfile(Profiles(), skeleton);
  return p != nullptr ? *p : DefaultRigProfile();
}

std::vector<std::string> ExampleRigs() {
  std::vector<std::string> files;
  const std::string dir = std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs";
  if (DIR* d = opendir(dir.c_str())) {
    while (dirent* e = readdir(d)) {
      const std::string name = e->d_name;
      if (name.size() > 4 && name.substr(name.size() - 4) == ".bvh") files.push_back(dir + "/" + name);
    }
    closedir(d);
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(FeaturePathTest, ExampleRigsRoundTripExactly) {
  const std::vector<std::string> files = ExampleRigs();
  ASSERT_GE(files.size(), 5u);
  for (const std::string& path : files) {
    auto bvh = ReadBvhFile(path);
    ASSERT_TRUE(bvh.ok()) << bvh.status().message();
    auto clip = EncodeClip(bvh->skeleton, bvh->motion, ProfileFor(bvh->skeleton), path);
    ASSERT_TRUE(clip.ok()) << clip.status().message();
    EXPECT_EQ(clip->features.num_frames, bvh->motion.num_frames);
    EXPECT_EQ(clip->features.num_joints, clip->rig.skeleton.num_joints());
    EXPECT_EQ(clip->features.dim, kDynamicFeatureDim);
    auto back = DecodeClip(*clip, DynamicToOutput(clip->features));
    ASSERT_TRUE(back.ok()) << back.status().message();
    ASSERT_EQ(back->num_frames, bvh->motion.num_frames);
    EXPECT_LT(LargestJointDistance(bvh->skeleton, bvh->motion, *back) / clip->rig.height, 1e-9)
        << path;
  }
}

TEST(FeaturePathTest, AWindowDecodesInPlaceFromItsStartFrame) {
  auto bvh = ReadBvhFile(std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs/human_accad_walk.bvh");
  ASSERT_TRUE(bvh.ok()) << bvh.status().message();
  auto clip = EncodeClip(bvh->skeleton, bvh->motion, ProfileFor(bvh->skeleton), "accad");
  ASSERT_TRUE(clip.ok()) << clip.status().message();
  // Frames [40, 104) of the output features, decoded from frame 40: the same world positions.
  const int start = 40, length = 64;
  OutputFeatures full = DynamicToOutput(clip->features), window;
  window.Reset(length, full.num_joints, full.dim, full.fps);
  std::copy(full.at(start, 0), full.at(start + length, 0), window.values.begin());
  auto back = DecodeClip(*clip, window, start);
  ASSERT_TRUE(back.ok()) << back.status().message();
  Motion expected = bvh->motion;
  const size_t j = static_cast<size_t>(expected.num_joints);
  expected.rotations.assign(bvh->motion.rotations.begin() + start * j,
                            bvh->motion.rotations.begin() + (start + length) * j);
  expected.translations.assign(bvh->motion.translations.begin() + start * j,
                               bvh->motion.translations.begin() + (start + length) * j);
  expected.num_frames = length;
  EXPECT_LT(LargestJointDistance(bvh->skeleton, expected, *back) / clip->rig.height, 1e-9);
  // A wrong start frame puts the window elsewhere: the check above can fail.
  auto misplaced = DecodeClip(*clip, window, 0);
  ASSERT_TRUE(misplaced.ok());
  EXPECT_GT(LargestJointDistance(bvh->skeleton, expected, *misplaced) / clip->rig.height, 0.05);
}

TEST(FeaturePathTest, ShapeMismatchIsAnErrorNotACrash) {
  auto bvh = ReadBvhFile(std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs/fox_walk.bvh");
  ASSERT_TRUE(bvh.ok());
  auto clip = EncodeClip(bvh->skeleton, bvh->motion, ProfileFor(bvh->skeleton), "fox");
  ASSERT_TRUE(clip.ok());
  OutputFeatures wrong;
  wrong.Reset(4, clip->rig.skeleton.num_joints() + 1, kOutputFeatureDim, 24.0);
  EXPECT_FALSE(DecodeClip(*clip, wrong).ok());
}

// Issue 2's acceptance check: every clip of the corpus, source -> canonical -> features ->
// output -> source, keeps every joint's world position within 1e-4 of the rig height (fps kept).
TEST(FeaturePathCorpusTest, EveryManifestClipRoundTripsThroughFeatures) {
  const std::string data = std::string(ANYRIG_SHARED_DIR) + "/data";
  auto manifest = ReadManifest(data + "/manifest.jsonl");
  if (!manifest.ok()) GTEST_SKIP() << manifest.status().message();
  const auto started = std::chrono::steady_clock::now();
  struct Worst {
    int clips = 0;
    long frames = 0;
    double error = 0;
    std::string file;
  };
  std::map<std::string, Worst> by_source;
  for (const ManifestEntry& entry : *manifest) {
    auto bvh = ReadBvhFile(data + "/" + entry.file);
    ASSERT_TRUE(bvh.ok()) << bvh.status().message();
    auto clip = EncodeClip(bvh->skeleton, bvh->motion, ProfileFor(bvh->skeleton, entry.skeleton),
                           entry.file);
    ASSERT_TRUE(clip.ok()) << clip.status().message();
    auto back = DecodeClip(*clip, DynamicToOutput(clip->features));
    ASSERT_TRUE(back.ok()) << entry.file << ": " << back.status().message();
    const double error =
        LargestJointDistance(bvh->skeleton, bvh->motion, *back) / clip->rig.height;
    EXPECT_LT(error, 1e-4) << entry.file;
    Worst& w = by_source[entry.source];
    ++w.clips;
    w.frames += bvh->motion.num_frames;
    if (error >= w.error) {
      w.error = error;
      w.file = entry.file;
    }
  }
  std::printf("| source | clips | frames | worst joint error (of height) | worst clip |\n");
  std::printf("|---|---|---|---|---|\n");
  for (const auto& [source, w] : by_source) {
    std::printf("| %s | %d | %ld | %.2e | %s |\n", source.c_str(), w.clips, w.frames, w.error,
                w.file.c_str());
  }
  std::printf("%zu clips in %.1f s\n", manifest->size(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
}

}  // namespace
}  // namespace anyrig
