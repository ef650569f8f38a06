#include "skeleton/rest_pose.h"

#include <gtest/gtest.h>

#include <random>

#include "skeleton/kinematics.h"
#include "skeleton/rotation.h"

namespace anyrig {
namespace {

// A Bandai-like chain: every bone along its parent's X axis, posture in the rotations, and
// position channels on the middle joint.
Skeleton LineRig() {
  Skeleton s;
  s.names = {"Root", "Hips", "Spine", "Head", "Leg"};
  s.parents = {-1, 0, 1, 2, 1};
  s.offsets = {{0, 0, 0}, {1, 90, -3}, {15, 0, 0}, {20, 0, 0}, {-40, 0, 0}};
  const std::vector<Channel> six = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                                    Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  const std::vector<Channel> three = {Channel::kZrotation, Channel::kXrotation,
                                      Channel::kYrotation};
  s.channels = {six, six, six, three, three};
  s.end_sites = {{3, {8, 0, 0}}, {4, {-45, 1, 0}}};
  return s;
}

Motion RandomMotion(const Skeleton& s, int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> angle(-170, 170), shift(-5, 5);
  const EulerOrder zxy = {2, 0, 1};
  Motion m = Motion::RestPose(s, frames, 30.0);
  for (int t = 0; t < frames; ++t) {
    for (int j = 0; j < s.num_joints(); ++j) {
      m.rotation(t, j) = EulerToQuaternion({angle(rng), angle(rng) / 2, angle(rng)}, zxy);
      if (s.HasPositionChannels(j)) {
        m.translation(t, j) = s.offsets[j] + Eigen::Vector3d(shift(rng), shift(rng), shift(rng));
      }
    }
  }
  return m;
}

void ExpectSameWorld(const WorldMotion& a, const WorldMotion& b, double tolerance) {
  ASSERT_EQ(a.positions.size(), b.positions.size());
  ASSERT_EQ(a.end_sites.size(), b.end_sites.size());
  for (size_t i = 0; i < a.positions.size(); ++i) {
    EXPECT_LT((a.positions[i] - b.positions[i]).norm(), tolerance) << "joint point " << i;
  }
  for (size_t i = 0; i < a.end_sites.size(); ++i) {
    EXPECT_LT((a.end_sites[i] - b.end_sites[i]).norm(), tolerance) << "End Site " << i;
  }
}

TEST(RestPoseTest, RebasingKeepsEveryWorldPositionExactly) {
  const Skeleton s = LineRig();
  const Motion motion = RandomMotion(s, 12, 7);
  auto rig = RebasedRig::Create(s, PoseAtFrame(motion, 3));
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  ASSERT_TRUE(rig->rebased().Validate().ok());
  const Motion rebased = rig->ToRebased(motion);
  ExpectSameWorld(ForwardKinematics(s, motion), ForwardKinematics(rig->rebased(), rebased), 1e-9);
}

TEST(RestPoseTest, ReferenceFrameBecomesTheIdentityPoseAndOffsetsAreBoneVectors) {
  const Skeleton s = LineRig();
  const Motion motion = RandomMotion(s, 5, 11);
  const Pose reference = PoseAtFrame(motion, 2);
  auto rig = RebasedRig::Create(s, reference);
  ASSERT_TRUE(rig.ok());
  const Motion rebased = rig->ToRebased(motion);
  const std::vector<Eigen::Vector3d> points = PosePoints(s, reference);
  for (int j = 0; j < s.num_joints(); ++j) {
    EXPECT_LT(rebased.rotation(2, j).angularDistance(Eigen::Quaterniond::Identity()), 1e-9) << j;
    if (j > 0) {
      const Eigen::Vector3d bone = points[j] - points[s.parents[j]];
      EXPECT_LT((rig->rebased().offsets[j] - bone).norm(), 1e-9) << j;
    }
  }
  // The rebased rest pose is the reference pose, End Sites included.
  const std::vector<Eigen::Vector3d> rest = PosePoints(rig->rebased(), RestPose(rig->rebased()));
  for (size_t i = 0; i < points.size(); ++i) EXPECT_LT((rest[i] - points[i]).norm(), 1e-9) << i;
}

TEST(RestPoseTest, InverseRestoresTheSourceMotionExactly) {
  const Skeleton s = LineRig();
  const Motion motion = RandomMotion(s, 8, 3);
  auto rig = RebasedRig::Create(s, PoseAtFrame(motion, 0));
  ASSERT_TRUE(rig.ok());
  const Motion back = rig->FromRebased(rig->ToRebased(motion));
  for (int t = 0; t < motion.num_frames; ++t) {
    for (int j = 0; j < s.num_joints(); ++j) {
      EXPECT_LT(back.rotation(t, j).angularDistance(motion.rotation(t, j)), 1e-9);
      EXPECT_LT((back.translation(t, j) - motion.translation(t, j)).norm(), 1e-9);
    }
  }
}

TEST(RestPoseTest, RestReferenceIsTheIdentityMapping) {
  const Skeleton s = LineRig();
  auto rig = RebasedRig::Create(s, RestPose(s));
  ASSERT_TRUE(rig.ok());
  for (int j = 0; j < s.num_joints(); ++j) {
    EXPECT_LT((rig->rebased().offsets[j] - s.offsets[j]).norm(), 1e-12);
  }
}

TEST(RestPoseTest, RejectsAPoseOfTheWrongSize) {
  const Skeleton s = LineRig();
  Pose pose = RestPose(s);
  pose.rotations.pop_back();
  pose.translations.pop_back();
  EXPECT_FALSE(RebasedRig::Create(s, pose).ok());
  pose = RestPose(s);
  pose.translations[2].x() = std::nan("");
  auto bad = RebasedRig::Create(s, pose);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("Spine"), std::string::npos);
  auto rig = RebasedRig::Create(s, RestPose(s));
  ASSERT_TRUE(rig.ok());
  Motion wrong = Motion::RestPose(s, 2, 30);
  wrong.num_joints = 2;
  EXPECT_THROW(rig->ToRebased(wrong), std::invalid_argument);
  EXPECT_THROW(PoseAtFrame(Motion::RestPose(s, 2, 30), 2), std::out_of_range);
}

}  // namespace
}  // namespace anyrig
