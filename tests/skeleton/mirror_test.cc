#include "skeleton/mirror.h"

#include <gtest/gtest.h>

#include <string>

#include "skeleton/bvh.h"
#include "skeleton/canonical.h"
#include "skeleton/kinematics.h"
#include "skeleton/rig_profile.h"

namespace anyrig {
namespace {

TEST(MirrorCaptionTest, SwapsSidesAsWholeWordsKeepingCase) {
  EXPECT_EQ(MirrorCaption("a man waves with his left hand"), "a man waves with his right hand");
  EXPECT_EQ(MirrorCaption("Right foot forward, then the left-hand side"),
            "Left foot forward, then the right-hand side");
  EXPECT_EQ(MirrorCaption("turns clockwise"), "turns counterclockwise");
  EXPECT_EQ(MirrorCaption("turns counter-clockwise twice"), "turns clockwise twice");
  EXPECT_EQ(MirrorCaption("steps leftwards"), "steps rightwards");
  EXPECT_EQ(MirrorCaption("eats leftovers, all right?"), "eats leftovers, all left?");
  EXPECT_EQ(MirrorCaption("a person walks forward"), "a person walks forward");
  EXPECT_EQ(MirrorCaption(""), "");
}

struct CanonicalClip {
  CanonicalRig rig;
  Motion motion;
};

CanonicalClip Canonical(const std::string& example) {
  Result<BvhFile> bvh = ReadBvhFile(std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs/" + example);
  EXPECT_TRUE(bvh.ok()) << bvh.status().message();
  RigProfile profile = DefaultRigProfile();
  profile.reference_pose.kind = ReferencePoseKind::kStanding;
  Result<CanonicalRig> rig = MakeCanonicalRig(bvh->skeleton, bvh->motion, profile);
  EXPECT_TRUE(rig.ok()) << rig.status().message();
  const double ground = EstimateGroundLevel(*rig, bvh->motion);
  return {*rig, ToCanonical(*rig, bvh->motion, ground)};
}

// On a real walk in canonical form: mirroring twice gives the clip back, and the mirrored
// clip puts each joint where its partner was, reflected (the rig's standing pose is nearly
// symmetric, so within a few percent of its height).
TEST(MirrorMotionTest, ARealWalkMirrorsOntoItsPartnersAndBack) {
  const CanonicalClip clip = Canonical("human_bandai_walk.bvh");
  const Skeleton& s = clip.rig.skeleton;
  Result<std::vector<int>> partners = MirrorPartners(s);
  ASSERT_TRUE(partners.ok()) << partners.status().message();
  const int left_hand = s.Find("Hand_L"), right_hand = s.Find("Hand_R");
  ASSERT_GE(left_hand, 0);
  ASSERT_GE(right_hand, 0);
  EXPECT_EQ((*partners)[left_hand], right_hand);
  EXPECT_EQ((*partners)[0], 0);

  const Motion once = MirrorMotion(s, clip.motion, *partners);
  const Motion twice = MirrorMotion(s, once, *partners);
  for (size_t i = 0; i < clip.motion.rotations.size(); ++i) {
    ASSERT_LT(clip.motion.rotations[i].angularDistance(twice.rotations[i]), 1e-12) << i;
    ASSERT_LT((clip.motion.translations[i] - twice.translations[i]).norm(), 1e-12) << i;
  }
  const WorldMotion a = ForwardKinematics(s, clip.motion), b = ForwardKinematics(s, once);
  // The left hand of the mirrored walk follows the right hand of the walk, reflected; the two
  // hands of the walk itself are half a cycle apart, so that is not where it already was.
  double worst = 0, own_side = 0;
  for (int t = 0; t < a.num_frames; ++t) {
    const Eigen::Vector3d root = a.position(t, 0), mirrored_root = b.position(t, 0);
    EXPECT_NEAR(mirrored_root.x(), -root.x(), 1e-9);
    for (int j = 0; j < a.num_joints; ++j) {
      Eigen::Vector3d p = a.position(t, (*partners)[j]) - root;
      p.x() = -p.x();
      worst = std::max(worst, (b.position(t, j) - mirrored_root - p).norm());
    }
    own_side = std::max(own_side, ((b.position(t, left_hand) - mirrored_root) -
                                   (a.position(t, left_hand) - root)).norm());
  }
  EXPECT_LT(worst, 0.05);     // rig heights
  EXPECT_GT(own_side, 0.1);
}

TEST(MirrorMotionTest, RigsThatCannotMirrorSaySo) {
  Skeleton s;
  s.names = {"Hips", "LeftUpLeg", "Spine", "RightUpLeg"};
  s.parents = {-1, 0, 0, 2};  // the right leg hangs from the spine: not a mirror of the left
  s.offsets = {Eigen::Vector3d::Zero(), {0.1, 0, 0}, {0, 0.2, 0}, {-0.1, -0.2, 0}};
  s.channels = std::vector<std::vector<Channel>>(4);
  Result<std::vector<int>> partners = MirrorPartners(s);
  ASSERT_FALSE(partners.ok());
  EXPECT_NE(partners.status().message().find("RightUpLeg"), std::string::npos)
      << partners.status().message();
  s.names = {"Root", "A", "B", "C"};
  partners = MirrorPartners(s);
  ASSERT_FALSE(partners.ok());
  EXPECT_NE(partners.status().message().find("no left/right"), std::string::npos);
}

}  // namespace
}  // namespace anyrig
