#include "render/stick_figure.h"

#include <gtest/gtest.h>

#include "skeleton/bvh.h"

namespace anyrig::render {
namespace {

TEST(StickFigureTest, SideFromName) {
  EXPECT_EQ(SideFromName("LeftUpLeg"), Side::kLeft);
  EXPECT_EQ(SideFromName("FrontLeg_L"), Side::kLeft);
  EXPECT_EQ(SideFromName("l_hip"), Side::kLeft);
  EXPECT_EQ(SideFromName("Arm.R"), Side::kRight);
  EXPECT_EQ(SideFromName("CC_Base_R_Thigh"), Side::kRight);
  EXPECT_EQ(SideFromName("RightHand"), Side::kRight);
  EXPECT_EQ(SideFromName("Hips"), Side::kCenter);
  EXPECT_EQ(SideFromName("Tail3"), Side::kCenter);
  EXPECT_EQ(SideFromName("Leg"), Side::kCenter);  // "leg" is not "l"
}

// A root handle on the floor, a hip that carries the motion, two legs, a head.
Skeleton TinyRig() {
  Skeleton s;
  s.names = {"Root", "Hips", "LeftLeg", "RightLeg", "Head"};
  s.parents = {-1, 0, 1, 1, 1};
  s.offsets = {{0, 0, 0}, {0, 1, 0}, {0.2, -1, 0}, {-0.2, -1, 0}, {0, 0.8, 0}};
  s.channels.assign(5, {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation});
  s.channels[1].insert(s.channels[1].begin(),
                       {Channel::kXposition, Channel::kYposition, Channel::kZposition});
  return s;
}

Motion Walk(const Skeleton& s, int frames) {
  Motion m = Motion::RestPose(s, frames, 30.0);
  for (int t = 0; t < frames; ++t) m.translation(t, 1) = Eigen::Vector3d(0.0, 1.0, 0.1 * t);
  return m;
}

TEST(StickFigureTest, FoldsStaticHandleAndFindsFloorAndFacing) {
  const Skeleton s = TinyRig();
  auto figure = BuildStickFigure(s, Walk(s, 10), UpAxis::kY);
  ASSERT_TRUE(figure.ok()) << figure.status().message();
  EXPECT_EQ(figure->num_frames, 10);
  EXPECT_EQ(figure->num_points, 5);
  EXPECT_EQ(figure->root_point, 1);
  EXPECT_FALSE(figure->drawn[0]);       // the handle is not drawn
  EXPECT_EQ(figure->bones.size(), 3u);  // hips-left, hips-right, hips-head
  for (const auto& bone : figure->bones) EXPECT_NE(bone.first, 0);
  EXPECT_NEAR(figure->ground, 0.0, 1e-9);  // feet at y = 0
  // Left is +X, so the character faces +Z.
  EXPECT_NEAR(figure->facing.y(), 1.0, 1e-9);
  EXPECT_NEAR(figure->point(9, 1).z(), 0.9, 1e-9);
  const auto mid = figure->PointsAt(4.5);
  EXPECT_NEAR(mid[1].z(), 0.45, 1e-9);
}

TEST(StickFigureTest, FrameRangeAndZUp) {
  const Skeleton s = TinyRig();
  auto figure = BuildStickFigure(s, Walk(s, 10), UpAxis::kZ, 2, 5);
  ASSERT_TRUE(figure.ok());
  EXPECT_EQ(figure->num_frames, 3);
  // Z up: source y becomes -z; source z (the walk) becomes y.
  EXPECT_NEAR(figure->point(0, 1).y(), 0.2, 1e-9);
  EXPECT_FALSE(BuildStickFigure(s, Walk(s, 10), UpAxis::kY, 5, 5).ok());
  EXPECT_FALSE(BuildStickFigure(s, Walk(s, 10), UpAxis::kY, 10, -1).ok());
}

TEST(StickFigureTest, AutoUpFindsAZUpRig) {
  // Z up: legs of two bones along -Z under the hips, the walk along +Y.
  Skeleton s;
  s.names = {"Hips", "LeftUpLeg", "LeftFoot", "RightUpLeg", "RightFoot", "Head"};
  s.parents = {-1, 0, 1, 0, 3, 0};
  s.offsets = {{0, 0, 1}, {0.2, 0, 0}, {0, 0, -1}, {-0.2, 0, 0}, {0, 0, -1}, {0, 0, 0.8}};
  s.channels.assign(6, {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation});
  s.channels[0].insert(s.channels[0].begin(),
                       {Channel::kXposition, Channel::kYposition, Channel::kZposition});
  ASSERT_TRUE(s.Validate().ok());
  Motion m = Motion::RestPose(s, 10, 30.0);
  for (int t = 0; t < 10; ++t) m.translation(t, 0) = Eigen::Vector3d(0.0, 0.1 * t, 1.0);
  auto figure = BuildStickFigure(s, m, UpAxis::kAuto);
  ASSERT_TRUE(figure.ok()) << figure.status().message();
  EXPECT_NEAR(figure->ground, 0.0, 1e-6);
  EXPECT_NEAR(figure->point(0, 0).y(), 1.0, 1e-6);  // the hips stand 1 above the floor
  EXPECT_NEAR(figure->point(0, 5).y(), 1.8, 1e-6);  // the head above them
  auto as_y_up = BuildStickFigure(s, m, UpAxis::kY);  // read as Y up it lies on its side
  ASSERT_TRUE(as_y_up.ok());
  EXPECT_NEAR(as_y_up->point(0, 5).y(), as_y_up->point(0, 0).y(), 1e-6);
}

TEST(StickFigureTest, RigWithoutMotionIsItsRestPose) {
  const Skeleton s = TinyRig();
  Motion none;
  auto figure = BuildStickFigure(s, none, UpAxis::kY);
  ASSERT_TRUE(figure.ok());
  EXPECT_EQ(figure->num_frames, 1);
  EXPECT_GE(figure->bones.size(), 3u);
}

TEST(StickFigureTest, ExampleRigsStandOnTheFloor) {
  for (const char* name :
       {"fox_walk", "spider_walk", "snake_walk", "human_bandai_walk", "trex_walk"}) {
    auto file = ReadBvhFile(std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs/" + name + ".bvh");
    ASSERT_TRUE(file.ok()) << file.status().message();
    auto figure = BuildStickFigure(file->skeleton, file->motion, UpAxis::kAuto);
    ASSERT_TRUE(figure.ok()) << name;
    EXPECT_GT(figure->bones.size(), 5u) << name;
    // Every frame has a point within 10% of the figure size of the floor, none far below it.
    for (int t = 0; t < figure->num_frames; ++t) {
      double lowest = 1e300;
      for (int p = 0; p < figure->num_points; ++p) {
        if (figure->drawn[p]) lowest = std::min(lowest, figure->point(t, p).y());
      }
      EXPECT_NEAR(lowest, figure->ground, 0.1 * figure->size) << name << " frame " << t;
    }
  }
}

}  // namespace
}  // namespace anyrig::render
