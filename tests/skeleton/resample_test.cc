#include "skeleton/resample.h"

#include <gtest/gtest.h>

#include "skeleton/rotation.h"

namespace anyrig {
namespace {

// Two joints; frame t: root at (t, 2t, 0), rotations t * 10 degrees about Y and about X.
Motion Ramp(int frames, double fps) {
  Motion m;
  m.fps = fps;
  m.num_frames = frames;
  m.num_joints = 2;
  m.rotations.resize(frames * 2);
  m.translations.resize(frames * 2);
  for (int t = 0; t < frames; ++t) {
    m.rotation(t, 0) = AxisRotation(1, 10.0 * t);
    m.rotation(t, 1) = AxisRotation(0, 10.0 * t);
    m.translation(t, 0) = Eigen::Vector3d(t, 2.0 * t, 0);
    m.translation(t, 1) = Eigen::Vector3d(0, 1, 0);
  }
  return m;
}

TEST(ResampleTest, DownsamplingByAnIntegerRatioKeepsFramesExactly) {
  const Motion m = Ramp(121, 120);
  auto out = ResampleMotion(m, 20);
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(out->num_frames, 21);
  EXPECT_EQ(out->fps, 20);
  for (int k = 0; k < out->num_frames; ++k) {
    for (int j = 0; j < 2; ++j) {
      EXPECT_EQ(out->rotation(k, j).coeffs(), m.rotation(6 * k, j).coeffs());
      EXPECT_EQ(out->translation(k, j), m.translation(6 * k, j));
    }
  }
}

TEST(ResampleTest, AFrameTimePrintedToSixDigitsLosesNoFrame) {
  // CMU's "Frame Time: 0.008333" is 120.005 fps: 343 frames are 56.998 frames at 20 fps
  const Motion m = Ramp(343, 1.0 / 0.008333);
  auto twenty = ResampleMotion(m, 20);
  ASSERT_TRUE(twenty.ok());
  EXPECT_EQ(twenty->num_frames, 58);
  EXPECT_EQ(twenty->translation(57, 0), m.translation(342, 0)) << "the last frame held";
  auto back = ResampleMotion(*twenty, m.fps);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->num_frames, 343);
  // 1.5% of a frame short is a frame short
  EXPECT_EQ(ResampleMotion(Ramp(31, 30.0 * 1.015), 20)->num_frames, 20);
}

TEST(ResampleTest, NonIntegerRatiosAreExactWhereFramesCoincide) {
  // 24 -> 20: every 6th source frame coincides with every 5th target frame.
  const Motion m = Ramp(25, 24);
  auto out = ResampleMotion(m, 20);
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(out->num_frames, 21);
  for (int k = 0; k < out->num_frames; k += 5) {
    EXPECT_EQ(out->translation(k, 0), m.translation(k * 6 / 5, 0)) << k;
  }
  // Frame 1 lies at source frame 1.2: lerp and slerp at 0.2.
  EXPECT_LT((out->translation(1, 0) - Eigen::Vector3d(1.2, 2.4, 0)).norm(), 1e-12);
  EXPECT_LT(out->rotation(1, 0).angularDistance(AxisRotation(1, 12.0)), 1e-12);
  // 30 -> 20 keeps frames 0, 3, 6, ... and halves between.
  const Motion thirty = Ramp(31, 30);
  auto twenty = ResampleMotion(thirty, 20);
  ASSERT_TRUE(twenty.ok());
  EXPECT_EQ(twenty->num_frames, 21);
  EXPECT_EQ(twenty->translation(2, 0), thirty.translation(3, 0));
  EXPECT_LT((twenty->translation(1, 0) - Eigen::Vector3d(1.5, 3.0, 0)).norm(), 1e-12);
}

TEST(ResampleTest, UpsamplingSlerpsMidpoints) {
  const Motion m = Ramp(3, 20);
  auto out = ResampleMotion(m, 60);
  ASSERT_TRUE(out.ok());
  ASSERT_EQ(out->num_frames, 7);
  EXPECT_EQ(out->translation(3, 0), m.translation(1, 0));
  EXPECT_EQ(out->translation(6, 0), m.translation(2, 0));
  EXPECT_LT(out->rotation(1, 1).angularDistance(AxisRotation(0, 10.0 / 3)), 1e-12);
  EXPECT_LT(out->rotation(4, 0).angularDistance(AxisRotation(1, 40.0 / 3)), 1e-12);
}

TEST(ResampleTest, SlerpTakesTheShortPathWhateverTheQuaternionSign) {
  Motion m = Ramp(2, 10);
  m.rotation(0, 0) = AxisRotation(1, 170);
  m.rotation(1, 0) = Eigen::Quaterniond(-AxisRotation(1, -170).coeffs());  // same as -170 deg
  auto out = ResampleMotion(m, 20);
  ASSERT_TRUE(out.ok());
  ASSERT_EQ(out->num_frames, 3);
  // Halfway between 170 and 190 (= -170) is 180, not 0.
  EXPECT_LT(out->rotation(1, 0).angularDistance(AxisRotation(1, 180)), 1e-9);
}

TEST(ResampleTest, SameRateIsACopyAndBadRatesAreErrors) {
  const Motion m = Ramp(5, 30);
  auto same = ResampleMotion(m, 30);
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same->num_frames, 5);
  EXPECT_EQ(same->translations, m.translations);
  EXPECT_FALSE(ResampleMotion(m, 0).ok());
  EXPECT_FALSE(ResampleMotion(m, -5).ok());
  EXPECT_FALSE(ResampleMotion(m, std::nan("")).ok());
  Motion empty = m;
  empty.num_frames = 0;
  empty.rotations.clear();
  empty.translations.clear();
  auto none = ResampleMotion(empty, 20);
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->num_frames, 0);
  // A single frame stays a single frame.
  auto one = ResampleMotion(Ramp(1, 120), 20);
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(one->num_frames, 1);
}

TEST(ResampleTest, AFrameCountAskedForIsExactAndItsTailHoldsTheLastFrame) {
  Motion m = Ramp(10, 30.0);
  auto out = ResampleMotion(m, 20.0, 9);
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(out->num_frames, 9);
  // 9 frames at 20 fps reach 0.4 s; the source ends at 0.3 s: frames 6.. hold its last frame.
  for (int k = 6; k < 9; ++k) {
    EXPECT_TRUE(out->translation(k, 0).isApprox(m.translation(9, 0))) << k;
  }
  EXPECT_EQ(CoveringFrames(10, 30.0, 20.0), 7);   // 0.3 s: 6 frames of 20 fps, + 1
  EXPECT_EQ(CoveringFrames(11, 30.0, 20.0), 8);   // 0.333 s needs the frame at 0.35 s
  EXPECT_EQ(CoveringFrames(343, 120.005, 20.0), 58);  // a frame time printed short
  EXPECT_EQ(CoveringFrames(0, 30.0, 20.0), 0);
}

}  // namespace
}  // namespace anyrig
