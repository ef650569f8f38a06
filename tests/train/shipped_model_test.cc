// Regression guard for the shipped default models (models/tokenizer.h5, models/generator.h5):
// the tokenizer reconstructs an example clip within the bound measured when it was committed;
// the generator belongs to that tokenizer, and what it makes of "walks" travels while what it
// makes of "stands still" does not. A later
// change to features, canonical form, the network or the codec that breaks the shipped model
// fails here. The bound is the measured value x 1.25, rounded up (see models/README.md).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <iostream>

#include "pipeline/motion_codec.h"
#include "pipeline/motion_generator.h"
#include "tests/train/train_test_util.h"
#include "train/evaluation.h"
#include "train/generator_probes.h"

namespace anyrig {
namespace {

constexpr double kBandaiWalkJointPositionBound = 2.6;  // % of rig height (measured 2.05)
constexpr double kBandaiWalkCrossRetargetBound = 7.7;   // x1e-3 (measured 6.13)

TEST(ShippedModelTest, LoadsAndReconstructsAnExampleClipWithinItsBound) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const std::string path = pipeline::DefaultTokenizerPath();
  ASSERT_TRUE(std::filesystem::exists(path)) << path << " is the shipped model";
  auto codec = pipeline::MotionCodec::Load(path, testing_support::Encoder());
  ASSERT_TRUE(codec.ok()) << codec.status().message();
  EXPECT_EQ((*codec)->model().config().name, "small");
  auto clip = (*codec)->PrepareClip(testing_support::SourceFile("examples/rigs/human_bandai_walk.bvh"));
  ASSERT_TRUE(clip.ok()) << clip.status().message();
  const train::ClipMetrics m = train::EvaluateReconstruction(**codec, *clip);
  const train::ClipMetrics rest = train::EvaluateRestPoseBaseline(*clip);
  std::cout << "shipped model, human_bandai_walk: JPL " << m.jp_local << " %h (rest pose "
            << rest.jp_local << ")\n";
  EXPECT_LT(m.jp_local, kBandaiWalkJointPositionBound);
  EXPECT_LT(m.jp_local, rest.jp_local) << "worse than standing still in the reference pose";
  auto tokens = (*codec)->Tokenize(*clip);
  ASSERT_TRUE(tokens.ok()) << tokens.status().message();
  EXPECT_EQ(tokens->size(1), 6);
  EXPECT_EQ(tokens->size(0), (clip->features.features.num_frames + 3) / 4);
}

// Retargeting the example walk onto its cross variant (a joint inserted in every limb bone,
// joints renamed: no profile matches, so it gets an unprofiled rig's reference pose, its frame
// 0): SAME's error relative to the root, as results/tokenizer.md measures it on test clips.
TEST(ShippedModelTest, RetargetsTheExampleWalkOntoAnUnprofiledVariantWithinItsBound) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  auto codec =
      pipeline::MotionCodec::Load(pipeline::DefaultTokenizerPath(), testing_support::Encoder());
  ASSERT_TRUE(codec.ok()) << codec.status().message();
  const std::string file = testing_support::SourceFile("examples/rigs/human_bandai_walk.bvh");
  auto clip = (*codec)->PrepareClip(file);
  ASSERT_TRUE(clip.ok()) << clip.status().message();
  // the rig and motion as read, which PrepareClip keeps
  const train::RigVariant variant =
      train::MakeInsertRenameVariant(clip->target.source, clip->source_motion);
  auto rig = (*codec)->PrepareRig(variant.skeleton, variant.motion, "cross variant");
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  auto result = (*codec)->Retarget(*clip, *rig);
  ASSERT_TRUE(result.ok()) << result.status().message();
  const double error = train::RetargetError(variant.skeleton, variant.motion, *result,
                                            rig->canonical.height, true);
  std::cout << "shipped model, human_bandai_walk onto its cross variant: retargeting error "
            << error << " (x1e-3, relative to the root)\n";
  EXPECT_LT(error, kBandaiWalkCrossRetargetBound);
}

TEST(ShippedModelTest, TheGeneratorWalksWhenAskedToAndStandsWhenAskedTo) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const std::string path = generator::DefaultGeneratorPath();
  ASSERT_TRUE(std::filesystem::exists(path)) << path << " is the shipped generator";
  auto codec =
      pipeline::MotionCodec::Load(pipeline::DefaultTokenizerPath(), testing_support::Encoder());
  ASSERT_TRUE(codec.ok()) << codec.status().message();
  auto gen = pipeline::MotionGenerator::Load(path, codec->get(), testing_support::Encoder());
  ASSERT_TRUE(gen.ok()) << gen.status().message();
  auto rig = (*codec)->PrepareRig(testing_support::SourceFile("examples/rigs/human_bandai_walk.bvh"));
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  auto probe_of = [&](const std::string& text, uint64_t seed) {
    pipeline::GenerateRequest r;
    r.text = text;
    r.seconds = 4;
    r.seed = seed;
    auto out = (*gen)->Generate(r, *rig);
    EXPECT_TRUE(out.ok()) << out.status().message();
    if (!out.ok()) return train::MotionProbe{};
    auto probe = train::MeasureMotion(*rig, out->motion);
    EXPECT_TRUE(probe.ok()) << probe.status().message();
    return probe.ok() ? *probe : train::MotionProbe{};
  };
  for (uint64_t seed : {0, 1}) {
    const train::MotionProbe walking = probe_of("a person walks forward", seed);
    const double walk = walking.root_speed;
    const double stand = probe_of("a person stands still", seed).root_speed;
    // it walks the way the rig faces, on the ground (the lowest joint, an ankle, sits near 0)
    EXPECT_GT(walking.forward, 0.7);
    EXPECT_LT(std::abs(walking.ground), 0.06);
    std::cout << "shipped generator, seed " << seed << ": walks " << walk << " heights/s, stands "
              << stand << ", walk direction cosine " << walking.forward << ", lowest joint "
              << walking.ground << "\n";
    EXPECT_GT(walk, 0.3);   // walking pace: the real example walk travels 0.86
    EXPECT_LT(stand, 0.15);
  }
}

}  // namespace
}  // namespace anyrig
