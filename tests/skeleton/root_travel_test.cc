#include "skeleton/root_travel.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <algorithm>
#include <filesystem>
#include <vector>

#include "skeleton/bvh.h"
#include "skeleton/feature_path.h"
#include "skeleton/kinematics.h"
#include "skeleton/resample.h"
#include "skeleton/rig_profile.h"

namespace anyrig {
namespace {

std::string SharedData() {
  const char* env = std::getenv("ANYRIG_SHARED_DIR");
  return std::string(env ? env : ANYRIG_SHARED_DIR) + "/data";
}

// The clip at 20 fps in canonical form (height 1, Y up, facing +Z).
FeatureClip Canonical(const std::string& file) {
  auto bvh = ReadBvhFile(SharedData() + "/" + file);
  EXPECT_TRUE(bvh.ok()) << bvh.status().message();
  auto motion = ResampleMotion(bvh->motion, 20);
  EXPECT_TRUE(motion.ok());
  auto clip = EncodeClip(bvh->skeleton, *motion, DefaultRigProfile(), file);
  EXPECT_TRUE(clip.ok()) << clip.status().message();
  return std::move(clip).value();
}

// Median horizontal speed (heights/s) of the lowest End Site from each frame to the next.
double StanceSlideSpeed(const Skeleton& s, const Motion& m) {
  const WorldMotion w = ForwardKinematics(s, m);
  std::vector<double> speed;
  for (int t = 0; t + 1 < w.num_frames; ++t) {
    int lowest = 0;
    for (int e = 0; e < w.num_end_sites; ++e) {
      if (w.end_site(t, e).y() < w.end_site(t, lowest).y()) lowest = e;
    }
    Eigen::Vector3d d = w.end_site(t + 1, lowest) - w.end_site(t, lowest);
    speed.push_back(Eigen::Vector2d(d.x(), d.z()).norm() * m.fps);
  }
  std::nth_element(speed.begin(), speed.begin() + speed.size() / 2, speed.end());
  return speed[speed.size() / 2];
}

class RootTravelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(SharedData() + "/manifest.jsonl"))
      GTEST_SKIP() << "no shared data at " << SharedData();
  }
};

class InPlaceLoopTest : public RootTravelTest,
                        public ::testing::WithParamInterface<const char*> {};

TEST_P(InPlaceLoopTest, TravelsForwardWithPlantedFeet) {
  const FeatureClip clip = Canonical(GetParam());
  const Skeleton& rig = clip.rig.skeleton;
  ASSERT_TRUE(IsInPlaceLocomotion(rig, clip.canonical));
  const Motion moved = AddRootTravel(rig, clip.canonical);
  const int last = moved.num_frames - 1;
  const Eigen::Vector3d travel = moved.translation(last, 0) - moved.translation(0, 0);
  const double seconds = last / moved.fps;
  // Walks and gallops cover a good part of a body height per second, forward (+Z).
  EXPECT_GT(travel.z() / seconds, 0.25);
  EXPECT_LT(std::abs(travel.x()), 0.25 * travel.z());
  // The lowest foot, which slid backward, slides much less (a landing foot still moves).
  EXPECT_LT(StanceSlideSpeed(rig, moved), 0.7 * StanceSlideSpeed(rig, clip.canonical))
      << travel.z() / seconds;
  EXPECT_FALSE(IsInPlaceLocomotion(rig, moved));
  // Only the root's ground position changes.
  for (int t = 0; t < moved.num_frames; ++t) {
    EXPECT_DOUBLE_EQ(moved.translation(t, 0).y(), clip.canonical.translation(t, 0).y());
    for (int j = 0; j < moved.num_joints; ++j) {
      EXPECT_TRUE(moved.rotation(t, j).isApprox(clip.canonical.rotation(t, j)));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Quaternius, InPlaceLoopTest,
                         ::testing::Values("quaternius/Alpaca__Gallop.bvh",
                                           "quaternius/Deer__Gallop.bvh",
                                           "quaternius/Bull__Gallop.bvh"));

TEST_F(RootTravelTest, IdleLoopAndCapturedWalkAreLeftAlone) {
  const FeatureClip idle = Canonical("quaternius/Alpaca__Idle.bvh");
  EXPECT_FALSE(IsInPlaceLocomotion(idle.rig.skeleton, idle.canonical));
  // Captured locomotion travels by itself: its root leaves the start.
  const FeatureClip walk = Canonical("bandai/ds1/dataset-1_walk_active_001.bvh");
  EXPECT_FALSE(IsInPlaceLocomotion(walk.rig.skeleton, walk.canonical));
}

}  // namespace
}  // namespace anyrig
