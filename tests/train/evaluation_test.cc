// The retargeting evaluation's rig variants and error on the real Bandai example clip: the
// insert-and-rename variant replays the source motion exactly (every source joint where it
// was), it says which source joint each of its joints is, the source's reference pose carried
// onto it resolves to the same rotations, and the error is 0 for the truth and grows with a
// displacement (which the root-relative error ignores when it is the root's).
#include "train/evaluation.h"

#include <gtest/gtest.h>

#include "skeleton/bvh.h"
#include "skeleton/canonical.h"
#include "skeleton/kinematics.h"
#include "skeleton/rest_pose.h"
#include "skeleton/rig_profile.h"
#include "tests/tokenizer/tokenizer_test_util.h"

namespace anyrig::train {
namespace {

BvhFile BandaiWalk() {
  auto bvh = ReadBvhFile(testing_support::ExampleRig("human_bandai_walk.bvh"));
  EXPECT_TRUE(bvh.ok()) << bvh.status().message();
  return bvh.ok() ? *bvh : BvhFile{};
}

TEST(EvaluationTest, TheInsertRenameVariantReplaysTheSourceMotion) {
  const BvhFile bvh = BandaiWalk();
  ASSERT_GT(bvh.motion.num_frames, 10);
  const RigVariant v = MakeInsertRenameVariant(bvh.skeleton, bvh.motion);
  ASSERT_TRUE(v.skeleton.Validate().ok());
  const int J = bvh.skeleton.num_joints(), N = v.skeleton.num_joints();
  ASSERT_EQ(static_cast<int>(v.source_joint.size()), N);
  int inserted = 0, renamed = 0;
  std::vector<int> seen(J, 0);
  for (int k = 0; k < N; ++k) {
    if (v.source_joint[k] < 0) {
      ++inserted;
      continue;
    }
    ++seen[v.source_joint[k]];
    renamed += v.skeleton.names[k] != bvh.skeleton.names[v.source_joint[k]];
  }
  EXPECT_EQ(N, J + inserted);
  EXPECT_GE(inserted, 8);  // arms and legs of both sides
  EXPECT_GE(renamed, 12);  // every sided joint: UpperArm_L -> LeftUpperArm
  for (int j = 0; j < J; ++j) EXPECT_EQ(seen[j], 1) << bvh.skeleton.names[j];
  const WorldMotion a = ForwardKinematics(bvh.skeleton, bvh.motion);
  const WorldMotion b = ForwardKinematics(v.skeleton, v.motion);
  for (int t = 0; t < bvh.motion.num_frames; t += 7) {
    for (int k = 0; k < N; ++k) {
      if (v.source_joint[k] < 0) continue;
      EXPECT_LT((a.position(t, v.source_joint[k]) - b.position(t, k)).norm(), 1e-6)
          << v.skeleton.names[k] << " frame " << t;
    }
  }
  // it matches no profile, so it gets an unprofiled rig's reference: Bandai's rest pose lays
  // the bones along X (implausible), so frame 0 of the clip
  auto canonical = MakeCanonicalRig(v.skeleton, v.motion, DefaultRigProfile());
  ASSERT_TRUE(canonical.ok()) << canonical.status().message();
  EXPECT_EQ(canonical->reference_source, "frame 0");
  const RigVariant lengths = MakeBoneLengthVariant(bvh.skeleton, bvh.motion, 3);
  ASSERT_EQ(static_cast<int>(lengths.source_joint.size()), J);
  for (int j = 0; j < J; ++j) EXPECT_EQ(lengths.source_joint[j], j);
}

TEST(EvaluationTest, TheCarriedReferencePoseIsTheSourcePoseOnTheVariant) {
  const BvhFile bvh = BandaiWalk();
  const RigVariant v = MakeInsertRenameVariant(bvh.skeleton, bvh.motion);
  const Pose source_reference = PoseAtFrame(bvh.motion, 5);
  const ReferencePoseSpec spec = CarriedReferencePose(v, source_reference);
  EXPECT_EQ(spec.kind, ReferencePoseKind::kPinned);
  auto pose = ResolvePinnedOrFramePose(spec, v.skeleton, v.motion);
  ASSERT_TRUE(pose.ok()) << pose.status().message();
  ASSERT_EQ(pose->num_joints(), v.skeleton.num_joints());
  for (int k = 0; k < v.skeleton.num_joints(); ++k) {
    const Eigen::Quaterniond expected = v.source_joint[k] < 0
                                            ? Eigen::Quaterniond::Identity()
                                            : source_reference.rotations[v.source_joint[k]];
    EXPECT_LT(pose->rotations[k].angularDistance(expected), 1e-6) << v.skeleton.names[k];
  }
}

TEST(EvaluationTest, TheProportionVariantScalesArmsLegsAndTheRestAndKeepsTheRotations) {
  auto bvh = ReadBvhFile(testing_support::ExampleRig("human_bandai_walk.bvh"));
  ASSERT_TRUE(bvh.ok());
  const Skeleton& s = bvh->skeleton;
  const RigVariant v = MakeProportionVariant(s, bvh->motion, 1.25, 0.85, 1.1);
  auto ratio = [&](const std::string& joint) {
    const int j = s.Find(joint);
    return v.skeleton.offsets[j].norm() / s.offsets[j].norm();
  };
  EXPECT_NEAR(ratio("LowerArm_L"), 1.25, 1e-12);  // inside the arm chain
  EXPECT_NEAR(ratio("LowerLeg_R"), 0.85, 1e-12);  // inside the leg chain
  EXPECT_NEAR(ratio("Neck"), 1.1, 1e-12);
  EXPECT_NEAR(ratio("Shoulder_L"), 1.1, 1e-12);   // where a chain leaves the trunk
  for (int t = 0; t < bvh->motion.num_frames; t += 7) {
    for (int j = 0; j < s.num_joints(); ++j) {
      EXPECT_TRUE(v.motion.rotation(t, j).isApprox(bvh->motion.rotation(t, j)));
    }
  }
  EXPECT_EQ(RetargetError(v.skeleton, v.motion, v.motion, 1.0), 0.0);
}

TEST(EvaluationTest, TheMeanPoseHoldsEachJointAndTheWorldErrorSeesIt) {
  auto bvh = ReadBvhFile(testing_support::ExampleRig("human_accad_walk.bvh"));
  ASSERT_TRUE(bvh.ok());
  const Skeleton& s = bvh->skeleton;
  const Motion mean = MeanPoseMotion(s, bvh->motion);
  const int knee = s.Find("LeftLeg");
  ASSERT_GE(knee, 0);
  for (int t = 1; t < mean.num_frames; ++t) {
    EXPECT_TRUE(mean.rotation(t, knee).isApprox(mean.rotation(0, knee)));
    EXPECT_TRUE(mean.translation(t, 0).isApprox(bvh->motion.translation(t, 0)));  // the path moves
  }
  EXPECT_EQ(MeanWorldError(s, bvh->motion, bvh->motion, 100), 0.0);
  const double pose = MeanWorldError(s, bvh->motion, mean, 100, true);
  EXPECT_GT(pose, 0.01);
  EXPECT_LT(pose, 0.5);
}

TEST(EvaluationTest, TheRetargetErrorIsZeroForTheTruthAndSeesADisplacement) {
  const BvhFile bvh = BandaiWalk();
  const double height = 170;  // the example rig is in cm
  EXPECT_DOUBLE_EQ(RetargetError(bvh.skeleton, bvh.motion, bvh.motion, height), 0.0);
  // the path joint (Bandai's Hips, under a static joint_Root) moved 10 cm along x from frame
  // 1 on: the joints under it are 10 cm off in those frames, the others not at all
  auto root = FindMotionRoot(bvh.skeleton, bvh.motion);  // the joint RetargetError follows
  ASSERT_TRUE(root.ok());
  const int path = *root;
  ASSERT_GT(path, 0);
  Motion moved = bvh.motion;
  for (int t = 1; t < moved.num_frames; ++t) moved.translation(t, path).x() += 10.0;
  const int J = bvh.skeleton.num_joints();
  int under_path = 0;
  for (int j = 0; j < J; ++j) {
    for (int a = j; a >= 0; a = bvh.skeleton.parents[a]) {
      if (a == path) {
        ++under_path;
        break;
      }
    }
  }
  const double T = bvh.motion.num_frames;
  const double per_joint = 100.0 * (T - 1) / (T * J) / (height * height) * 1000.0;
  EXPECT_NEAR(RetargetError(bvh.skeleton, bvh.motion, moved, height), per_joint * under_path,
              1e-9);
  // relative to the root, the joints under it are right and the ones above it 10 cm off
  EXPECT_NEAR(RetargetError(bvh.skeleton, bvh.motion, moved, height, /*relative_to_root=*/true),
              per_joint * (J - under_path), 1e-9);
}

}  // namespace
}  // namespace anyrig::train
