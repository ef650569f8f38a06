#include "skeleton/kinematics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "skeleton/rotation.h"

namespace anyrig {
namespace {

// Planar arm: shoulder at the root position, upper arm 2 along +X, forearm 1 along +X, End Site
// (hand tip) 0.5 along +X.
Skeleton Arm() {
  Skeleton s;
  s.names = {"shoulder", "elbow", "wrist"};
  s.parents = {-1, 0, 1};
  s.offsets = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 0, 0), Eigen::Vector3d(1, 0, 0)};
  s.channels = {{Channel::kXposition, Channel::kYposition, Channel::kZposition, Channel::kZrotation,
                 Channel::kYrotation, Channel::kXrotation},
                {Channel::kZrotation, Channel::kYrotation, Channel::kXrotation},
                {Channel::kZrotation, Channel::kYrotation, Channel::kXrotation}};
  s.end_sites = {EndSite{2, Eigen::Vector3d(0.5, 0, 0)}};
  return s;
}

bool Near(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return (a - b).norm() < 1e-12; }

TEST(KinematicsTest, RestPoseWorldAddsOffsets) {
  const WorldMotion w = RestPoseWorld(Arm());
  ASSERT_EQ(w.num_frames, 1);
  EXPECT_TRUE(Near(w.position(0, 1), Eigen::Vector3d(2, 0, 0)));
  EXPECT_TRUE(Near(w.position(0, 2), Eigen::Vector3d(3, 0, 0)));
  EXPECT_TRUE(Near(w.end_site(0, 0), Eigen::Vector3d(3.5, 0, 0)));
}

TEST(KinematicsTest, BentElbowHandComputed) {
  const Skeleton s = Arm();
  Motion m = Motion::RestPose(s, 2, 30.0);
  // Frame 0: shoulder +90 about Z (arm points +Y), elbow +90 about Z (forearm points -X).
  m.rotation(0, 0) = AxisRotation(2, 90);
  m.rotation(0, 1) = AxisRotation(2, 90);
  // Frame 1: root moved to (5,0,0); elbow -90 about Y: forearm +X -> +Z.
  m.translation(1, 0) = Eigen::Vector3d(5, 0, 0);
  m.rotation(1, 1) = AxisRotation(1, -90);
  const WorldMotion w = ForwardKinematics(s, m);
  EXPECT_TRUE(Near(w.position(0, 1), Eigen::Vector3d(0, 2, 0)));
  EXPECT_TRUE(Near(w.position(0, 2), Eigen::Vector3d(-1, 2, 0)));
  EXPECT_TRUE(Near(w.end_site(0, 0), Eigen::Vector3d(-1.5, 2, 0)));
  EXPECT_TRUE(w.rotation(0, 2).isApprox(AxisRotation(2, 180), 1e-12) ||
              w.rotation(0, 2).coeffs().isApprox(-AxisRotation(2, 180).coeffs(), 1e-12));
  EXPECT_TRUE(Near(w.position(1, 1), Eigen::Vector3d(7, 0, 0)));
  EXPECT_TRUE(Near(w.position(1, 2), Eigen::Vector3d(7, 0, 1)));
  EXPECT_TRUE(Near(w.end_site(1, 0), Eigen::Vector3d(7, 0, 1.5)));
}

TEST(KinematicsTest, ChildRotationComposesWithParent) {
  // Rz(90) on the shoulder then Rx(90) on the elbow: the wrist offset +X is turned by Rz(90)Rx(90)
  // = +Y.
  const Skeleton s = Arm();
  Motion m = Motion::RestPose(s, 1, 30.0);
  m.rotation(0, 0) = AxisRotation(2, 90);
  m.rotation(0, 1) = AxisRotation(0, 90);
  const WorldMotion w = ForwardKinematics(s, m);
  EXPECT_TRUE(Near(w.position(0, 2), Eigen::Vector3d(0, 3, 0)));
  // The End Site hangs off the wrist, whose frame is Rz(90)Rx(90): its +X maps to +Y.
  EXPECT_TRUE(Near(w.end_site(0, 0), Eigen::Vector3d(0, 3.5, 0)));
}

TEST(KinematicsTest, AnimatedInnerTranslationReplacesOffset) {
  const Skeleton s = Arm();
  Motion m = Motion::RestPose(s, 1, 30.0);
  m.translation(0, 2) = Eigen::Vector3d(0, 4, 0);  // a stretched forearm along +Y
  const WorldMotion w = ForwardKinematics(s, m);
  EXPECT_TRUE(Near(w.position(0, 2), Eigen::Vector3d(2, 4, 0)));
}

TEST(KinematicsTest, ZeroFramesGiveEmptyWorld) {
  const Skeleton s = Arm();
  const WorldMotion w = ForwardKinematics(s, Motion::RestPose(s, 0, 30.0));
  EXPECT_EQ(w.num_frames, 0);
  EXPECT_TRUE(w.positions.empty());
  EXPECT_TRUE(w.end_sites.empty());
}

}  // namespace
}  // namespace anyrig
