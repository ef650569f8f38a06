#include "skeleton/skeleton.h"

#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <vector>

namespace anyrig {
namespace {

// root -> a -> b, root -> c; End Site on b.
Skeleton SmallTree() {
  Skeleton s;
  s.names = {"root", "a", "b", "c"};
  s.parents = {-1, 0, 1, 0};
  s.offsets = {Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 2, 0),
               Eigen::Vector3d(-1, 0, 0)};
  s.channels = {{Channel::kXposition, Channel::kYposition, Channel::kZposition, Channel::kZrotation,
                 Channel::kXrotation, Channel::kYrotation},
                {Channel::kZrotation},
                {},
                {Channel::kYposition, Channel::kXrotation}};
  s.end_sites = {EndSite{2, Eigen::Vector3d(0, 1, 0)}};
  return s;
}

TEST(SkeletonTest, ValidTreePassesValidation) { EXPECT_TRUE(SmallTree().Validate().ok()); }

TEST(SkeletonTest, ChildrenAndFind) {
  const Skeleton s = SmallTree();
  EXPECT_EQ(s.Children(0), (std::vector<int>{1, 3}));
  EXPECT_EQ(s.Children(1), (std::vector<int>{2}));
  EXPECT_TRUE(s.Children(2).empty());
  EXPECT_EQ(s.Find("c"), 3);
  EXPECT_EQ(s.Find("C"), -1);
}

TEST(SkeletonTest, HasPositionChannels) {
  const Skeleton s = SmallTree();
  EXPECT_TRUE(s.HasPositionChannels(0));
  EXPECT_FALSE(s.HasPositionChannels(1));
  EXPECT_FALSE(s.HasPositionChannels(2));
  EXPECT_TRUE(s.HasPositionChannels(3));
}

TEST(SkeletonTest, ChannelNames) {
  EXPECT_STREQ(ChannelName(Channel::kXposition), "Xposition");
  EXPECT_STREQ(ChannelName(Channel::kZrotation), "Zrotation");
  EXPECT_TRUE(IsPositionChannel(Channel::kZposition));
  EXPECT_FALSE(IsPositionChannel(Channel::kXrotation));
}

TEST(SkeletonTest, ValidationRejectsBrokenInvariants) {
  Skeleton empty;
  EXPECT_FALSE(empty.Validate().ok());

  Skeleton s = SmallTree();
  s.parents[2] = 3;  // parent listed after the child
  EXPECT_NE(s.Validate().message().find("'b'"), std::string::npos);

  s = SmallTree();
  s.names[3] = "a";
  EXPECT_NE(s.Validate().message().find("duplicate joint name 'a'"), std::string::npos);

  s = SmallTree();
  s.parents[0] = 1;
  EXPECT_FALSE(s.Validate().ok());

  s = SmallTree();
  s.offsets[1].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(s.Validate().message().find("non-finite"), std::string::npos);

  s = SmallTree();
  s.channels.pop_back();
  EXPECT_FALSE(s.Validate().ok());

  s = SmallTree();
  s.end_sites[0].parent = 9;
  EXPECT_FALSE(s.Validate().ok());
}

TEST(SkeletonTest, RestPoseMotionHasOffsetsAndIdentityRotations) {
  const Skeleton s = SmallTree();
  const Motion m = Motion::RestPose(s, 3, 24.0);
  EXPECT_EQ(m.num_frames, 3);
  EXPECT_EQ(m.num_joints, 4);
  EXPECT_EQ(m.fps, 24.0);
  ASSERT_EQ(m.rotations.size(), 12u);
  for (int t = 0; t < 3; ++t) {
    for (int j = 0; j < 4; ++j) {
      EXPECT_EQ(m.translation(t, j), s.offsets[j]);
      EXPECT_TRUE(m.rotation(t, j).isApprox(Eigen::Quaterniond::Identity()));
    }
  }
  EXPECT_TRUE(Motion::RestPose(s, 0, 30.0).rotations.empty());
}

}  // namespace
}  // namespace anyrig
