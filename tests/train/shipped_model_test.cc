// Regression guard for the shipped default tokenizer (models/tokenizer.h5): it loads, and it
// reconstructs an example clip within the bound measured when it was committed. A later
// change to features, canonical form, the network or the codec that breaks the shipped model
// fails here. The bound is the measured value x 1.25, rounded up (see models/README.md).
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>

#include "tests/train/train_test_util.h"
#include "train/evaluation.h"
#include "train/motion_codec.h"

namespace anyrig {
namespace {

constexpr double kBandaiWalkJointPositionBound = 3.8;  // % of rig height (measured 3.03)

TEST(ShippedModelTest, LoadsAndReconstructsAnExampleClipWithinItsBound) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const std::string path = train::DefaultTokenizerPath();
  ASSERT_TRUE(std::filesystem::exists(path)) << path << " is the shipped model";
  auto codec = train::MotionCodec::Load(path, testing_support::Encoder());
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

}  // namespace
}  // namespace anyrig
