#include "skeleton/features.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "skeleton/bvh.h"
#include "skeleton/canonical.h"
#include "skeleton/kinematics.h"
#include "skeleton/rotation.h"

namespace anyrig {
namespace {

using Eigen::Quaterniond;
using Eigen::Vector3d;

Skeleton MakeSkeleton(const std::vector<int>& parents, const std::vector<Vector3d>& offsets) {
  Skeleton s;
  for (size_t j = 0; j < parents.size(); ++j) {
    s.names.push_back("j" + std::to_string(j));
    s.parents.push_back(parents[j]);
    s.offsets.push_back(offsets[j]);
    if (j == 0) {
      s.channels.push_back({Channel::kXposition, Channel::kYposition, Channel::kZposition,
                            Channel::kZrotation, Channel::kXrotation, Channel::kYrotation});
    } else {
      s.channels.push_back({Channel::kZrotation, Channel::kXrotation, Channel::kYrotation});
    }
  }
  EXPECT_TRUE(s.Validate().ok());
  return s;
}

Quaterniond Yaw(double radians) {
  return Quaterniond(Eigen::AngleAxisd(radians, Vector3d::UnitY()));
}

// Largest world-position distance between two motions of one rig.
double MaxPositionError(const Skeleton& skeleton, const Motion& a, const Motion& b) {
  const WorldMotion wa = ForwardKinematics(skeleton, a);
  const WorldMotion wb = ForwardKinematics(skeleton, b);
  double worst = 0.0;
  for (size_t i = 0; i < wa.positions.size(); ++i) {
    worst = std::max(worst, (wa.positions[i] - wb.positions[i]).norm());
  }
  for (size_t i = 0; i < wa.end_sites.size(); ++i) {
    worst = std::max(worst, (wa.end_sites[i] - wb.end_sites[i]).norm());
  }
  return worst;
}

Motion RoundTrip(const Skeleton& skeleton, const Motion& motion,
                 const FeatureOptions& options = {}) {
  Result<DynamicFeatures> features = ComputeDynamicFeatures(skeleton, motion, options);
  EXPECT_TRUE(features.ok()) << features.status().message();
  Result<Motion> back =
      OutputToMotion(skeleton, DynamicToOutput(*features), MotionRootStart(motion));
  EXPECT_TRUE(back.ok()) << back.status().message();
  return *back;
}

TEST(FeaturesTest, ChannelLayoutIsContiguous) {
  EXPECT_EQ(kFeatureX, kFeatureQ + 6);
  EXPECT_EQ(kFeatureVq, kFeatureX + 3);
  EXPECT_EQ(kFeatureVx, kFeatureVq + 6);
  EXPECT_EQ(kFeatureR, kFeatureVx + 3);
  EXPECT_EQ(kFeatureC, kFeatureR + 4);
  EXPECT_EQ(kFeatureT, kFeatureC + 1);
  EXPECT_EQ(kDynamicFeatureDim, kFeatureT + 3);
  EXPECT_EQ(kOutputFeatureDim, 14);
  EXPECT_STREQ(DynamicChannelName(kFeatureVx + 1), "vx1");
  EXPECT_STREQ(DynamicChannelName(kFeatureC), "c");
  EXPECT_STREQ(DynamicChannelName(26), "?");
}

// Root at height 0.5 sliding along +X at 1.5 units/s, a foot 0.5 below it.
TEST(FeaturesTest, TwoJointRigMovingAlongXHasKnownVelocityAndRootDisplacement) {
  const Skeleton rig = MakeSkeleton({-1, 0}, {Vector3d::Zero(), Vector3d(0, -0.5, 0)});
  const double fps = 20.0, speed = 1.5;
  Motion m = Motion::RestPose(rig, 5, fps);
  for (int t = 0; t < 5; ++t) m.translation(t, 0) = Vector3d(2.0 + speed * t / fps, 0.5, -1.0);
  Result<DynamicFeatures> f = ComputeDynamicFeatures(rig, m);
  ASSERT_TRUE(f.ok()) << f.status().message();
  ASSERT_EQ(f->dim, kDynamicFeatureDim);
  for (int t = 0; t < 5; ++t) {
    for (int j = 0; j < 2; ++j) {
      const double* v = f->at(t, j);
      EXPECT_NEAR(v[kFeatureVx + 0], speed, 1e-12) << t << " " << j;
      EXPECT_NEAR(v[kFeatureVx + 1], 0.0, 1e-12);
      EXPECT_NEAR(v[kFeatureVx + 2], 0.0, 1e-12);
      // Facing frame: origin under the root, so x is (0, height, 0).
      EXPECT_NEAR(v[kFeatureX + 0], 0.0, 1e-12);
      EXPECT_NEAR(v[kFeatureX + 1], j == 0 ? 0.5 : 0.0, 1e-12);
      EXPECT_NEAR(v[kFeatureX + 2], 0.0, 1e-12);
      // Identity rotations, identity angular velocity.
      EXPECT_NEAR(v[kFeatureQ + 0], 1.0, 1e-12);
      EXPECT_NEAR(v[kFeatureQ + 4], 1.0, 1e-12);
      EXPECT_NEAR(v[kFeatureVq + 0], 1.0, 1e-12);
      EXPECT_NEAR(v[kFeatureVq + 4], 1.0, 1e-12);
      // The foot is on the ground but sliding at 1.5 heights/s: no contact.
      EXPECT_EQ(v[kFeatureC], 0.0);
    }
    const double* r = f->at(t, 0) + kFeatureR;
    EXPECT_NEAR(r[0], 0.0, 1e-12);
    EXPECT_NEAR(r[1], t == 0 ? 0.0 : speed / fps, 1e-12);
    EXPECT_NEAR(r[2], 0.0, 1e-12);
    EXPECT_NEAR(r[3], 0.5, 1e-12);
    for (int k = 0; k < 4; ++k) EXPECT_EQ(f->at(t, 1)[kFeatureR + k], 0.0);
  }
}

// Root turning 0.1 rad per frame and walking 0.05 per frame along its own forward axis.
TEST(FeaturesTest, TurningRootGivesHeadingChangeAndForwardDisplacement) {
  const Skeleton rig = MakeSkeleton({-1, 0}, {Vector3d::Zero(), Vector3d(0.2, 0, 0)});
  const int frames = 80;  // heading passes +-pi on the way
  Motion m = Motion::RestPose(rig, frames, 30.0);
  Vector3d position(0.3, 0.9, 0.7);
  for (int t = 0; t < frames; ++t) {
    const double heading = 1.0 + 0.1 * t;
    m.rotation(t, 0) = Yaw(heading) * Quaterniond(Eigen::AngleAxisd(0.3, Vector3d::UnitX()));
    m.translation(t, 0) = position;
    position += 0.05 * Vector3d(std::sin(heading), 0, std::cos(heading));
  }
  Result<DynamicFeatures> f = ComputeDynamicFeatures(rig, m);
  ASSERT_TRUE(f.ok());
  const Vector6d root_q = QuaternionTo6D(Quaterniond(Eigen::AngleAxisd(0.3, Vector3d::UnitX())));
  for (int t = 0; t < frames; ++t) {
    const double* r = f->at(t, 0) + kFeatureR;
    EXPECT_NEAR(r[0], t == 0 ? 0.0 : 0.1, 1e-12) << t;
    EXPECT_NEAR(r[1], 0.0, 1e-12) << t;
    EXPECT_NEAR(r[2], t == 0 ? 0.0 : 0.05, 1e-12) << t;
    EXPECT_NEAR(r[3], 0.9, 1e-12);
    // The root's 6D has its heading removed: the same pitch every frame.
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(f->at(t, 0)[kFeatureQ + k], root_q[k], 1e-12);
  }
}

TEST(FeaturesTest, RootRotationHasNoHeading) {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  const Skeleton rig = MakeSkeleton({-1}, {Vector3d::Zero()});
  Motion m = Motion::RestPose(rig, 50, 30.0);
  for (int t = 0; t < 50; ++t) {
    m.rotation(t, 0) = Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng)).normalized();
  }
  Result<DynamicFeatures> f = ComputeDynamicFeatures(rig, m);
  ASSERT_TRUE(f.ok());
  for (int t = 0; t < 50; ++t) {
    Vector6d q;
    for (int k = 0; k < 6; ++k) q[k] = f->at(t, 0)[kFeatureQ + k];
    EXPECT_NEAR(FrameHeading(SixDToQuaternion(q)), 0.0, 1e-9) << t;
    const Quaterniond expected = Yaw(-FrameHeading(m.rotation(t, 0))) * m.rotation(t, 0);
    EXPECT_LT(GeodesicAngle(SixDToQuaternion(q), expected), 1e-7);  // acos resolution
  }
}

TEST(FeaturesTest, HeadingIsYawEquivariantAndFiniteWhenRootPointsUpOrDown) {
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  for (int i = 0; i < 200; ++i) {
    const Quaterniond q =
        Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng)).normalized();
    const double yaw = 3.0 * normal(rng);
    const double a = FrameHeading(Yaw(yaw) * q), b = FrameHeading(q);
    EXPECT_NEAR(std::remainder(a - b - yaw, 2 * M_PI), 0.0, 1e-9);
  }
  // Forward axis straight down (pitch +90) and straight up (pitch -90) after a yaw of 0.5:
  // the heading is the limit of the pure-pitch sweep, 0.5, and stays near it on the way.
  for (double pitch_deg : {-90.0, 90.0}) {
    double previous = 0.5;
    for (double f = 0.0; f <= 1.0 + 1e-12; f += 0.01) {
      const double pitch = pitch_deg * f * M_PI / 180.0;
      const Quaterniond q = Yaw(0.5) * Quaterniond(Eigen::AngleAxisd(pitch, Vector3d::UnitX())) *
                            Quaterniond(Eigen::AngleAxisd(0.2, Vector3d::UnitZ()));  // some roll
      const double h = FrameHeading(q);
      ASSERT_TRUE(std::isfinite(h));
      EXPECT_LT(std::abs(std::remainder(h - previous, 2 * M_PI)), 0.1) << pitch_deg * f;
      previous = h;
    }
  }
  for (double pitch_deg : {-90.0, -85.0, -70.0, -45.0, 45.0, 70.0, 85.0, 90.0}) {  // no roll
    const double pitch = pitch_deg * M_PI / 180.0;
    EXPECT_NEAR(FrameHeading(Yaw(0.5) * Quaterniond(Eigen::AngleAxisd(pitch, Vector3d::UnitX()))),
                0.5, 1e-12)
        << pitch_deg;
  }
  EXPECT_NEAR(FrameHeading(Yaw(0.5) * Quaterniond(Eigen::AngleAxisd(M_PI / 2, Vector3d::UnitX()))),
              0.5, 1e-12);
  EXPECT_NEAR(FrameHeading(Yaw(0.5) * Quaterniond(Eigen::AngleAxisd(-M_PI / 2, Vector3d::UnitX()))),
              0.5, 1e-12);
}

TEST(FeaturesTest, ContactOnRestingFootOnly) {
  // Root high up, three feet: resting on the ground, lifted, sliding on the ground.
  const Skeleton rig = MakeSkeleton(
      {-1, 0, 0, 0},
      {Vector3d::Zero(), Vector3d(0, -0.98, 0), Vector3d(0.2, -0.7, 0), Vector3d(-0.2, -0.98, 0)});
  const double fps = 30.0;
  Motion m = Motion::RestPose(rig, 4, fps);
  for (int t = 0; t < 4; ++t) {
    m.translation(t, 0) = Vector3d(0, 1.0, 0);
    m.translation(t, 3) = rig.offsets[3] + Vector3d(0.9 * t / fps, 0, 0);  // 0.9 heights/s
  }
  Result<DynamicFeatures> f = ComputeDynamicFeatures(rig, m);
  ASSERT_TRUE(f.ok());
  for (int t = 0; t < 4; ++t) {
    EXPECT_EQ(f->at(t, 0)[kFeatureC], 0.0);
    EXPECT_EQ(f->at(t, 1)[kFeatureC], 1.0) << t;
    EXPECT_EQ(f->at(t, 2)[kFeatureC], 0.0);
    EXPECT_EQ(f->at(t, 3)[kFeatureC], 0.0) << t;
  }
  // The thresholds scale with the rig height: the same clip scaled by 10 gives the same labels.
  Skeleton big = rig;
  for (auto& o : big.offsets) o *= 10.0;
  Motion big_motion = m;
  for (auto& p : big_motion.translations) p *= 10.0;
  FeatureOptions options;
  options.height = 10.0;
  Result<DynamicFeatures> g = ComputeDynamicFeatures(big, big_motion, options);
  ASSERT_TRUE(g.ok());
  for (int t = 0; t < 4; ++t) {
    for (int j = 0; j < 4; ++j) EXPECT_EQ(g->at(t, j)[kFeatureC], f->at(t, j)[kFeatureC]);
  }
  // A single frame labels by height alone.
  Motion one = Motion::RestPose(rig, 1, fps);
  one.translation(0, 0) = Vector3d(0, 1.0, 0);
  Result<DynamicFeatures> h = ComputeDynamicFeatures(rig, one);
  ASSERT_TRUE(h.ok());
  EXPECT_EQ(h->at(0, 1)[kFeatureC], 1.0);
  EXPECT_EQ(h->at(0, 2)[kFeatureC], 0.0);
}

TEST(FeaturesTest, TranslationFeatureOnlyWhereAnimated) {
  const Skeleton rig =
      MakeSkeleton({-1, 0, 1}, {Vector3d::Zero(), Vector3d(0, 0.3, 0), Vector3d(0, 0.3, 0)});
  Motion m = Motion::RestPose(rig, 6, 24.0);
  for (int t = 0; t < 6; ++t) {
    m.translation(t, 0) = Vector3d(0.1 * t, 0.4, 0);  // root translation lives in r, not t
    m.translation(t, 2) = rig.offsets[2] + Vector3d(0, 0.02 * t, 0.01);
  }
  Result<DynamicFeatures> f = ComputeDynamicFeatures(rig, m);
  ASSERT_TRUE(f.ok());
  for (int t = 0; t < 6; ++t) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(f->at(t, 0)[kFeatureT + k], 0.0);
      EXPECT_EQ(f->at(t, 1)[kFeatureT + k], 0.0);
    }
    EXPECT_NEAR(f->at(t, 2)[kFeatureT + 1], 0.02 * t, 1e-15);
    EXPECT_NEAR(f->at(t, 2)[kFeatureT + 2], 0.01, 1e-15);
  }
  EXPECT_EQ(AnimatedTranslationJoints(rig, m, 1e-3), (std::vector<bool>{false, false, true}));
  EXPECT_EQ(AnimatedTranslationJoints(rig, m, 0.5), (std::vector<bool>{false, false, false}));
}

TEST(FeaturesTest, AngularVelocityOfSteadySpin) {
  const Skeleton rig = MakeSkeleton({-1, 0}, {Vector3d::Zero(), Vector3d(0, 0.5, 0)});
  Motion m = Motion::RestPose(rig, 5, 30.0);
  for (int t = 0; t < 5; ++t)
    m.rotation(t, 1) = Quaterniond(Eigen::AngleAxisd(0.07 * t, Vector3d::UnitX()));
  Result<DynamicFeatures> f = ComputeDynamicFeatures(rig, m);
  ASSERT_TRUE(f.ok());
  const Vector6d step = QuaternionTo6D(Quaterniond(Eigen::AngleAxisd(0.07, Vector3d::UnitX())));
  const Vector6d identity = QuaternionTo6D(Quaterniond::Identity());
  for (int t = 0; t < 5; ++t) {
    for (int k = 0; k < 6; ++k) {
      EXPECT_NEAR(f->at(t, 1)[kFeatureVq + k], t == 0 ? identity[k] : step[k], 1e-12);
      EXPECT_NEAR(f->at(t, 0)[kFeatureVq + k], identity[k], 1e-12);
    }
  }
}

// A random tree with random offsets, random (rough) rotations, a wandering root and animated
// translations on some inner joints.
struct RandomClip {
  Skeleton skeleton;
  Motion motion;
};

RandomClip MakeRandomClip(std::mt19937* rng, int joints, int frames) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<int> parents{-1};
  std::vector<Vector3d> offsets{Vector3d::Zero()};
  for (int j = 1; j < joints; ++j) {
    parents.push_back(std::uniform_int_distribution<int>(0, j - 1)(*rng));
    offsets.push_back(0.2 * Vector3d(normal(*rng), normal(*rng), normal(*rng)));
  }
  RandomClip clip;
  clip.skeleton = MakeSkeleton(parents, offsets);
  clip.skeleton.end_sites.push_back({joints - 1, Vector3d(0.1, 0.05, 0)});
  clip.motion = Motion::RestPose(clip.skeleton, frames, 20.0 + 100.0 * uniform(*rng));
  std::vector<bool> animated(joints);
  for (int j = 1; j < joints; ++j) animated[j] = uniform(*rng) < 0.3;
  Vector3d root(normal(*rng), 0.5, normal(*rng));
  for (int t = 0; t < frames; ++t) {
    root += 0.05 * Vector3d(normal(*rng), 0.2 * normal(*rng), normal(*rng));
    clip.motion.translation(t, 0) = root;
    for (int j = 0; j < joints; ++j) {
      clip.motion.rotation(t, j) =
          Quaterniond(normal(*rng), normal(*rng), normal(*rng), normal(*rng)).normalized();
      if (animated[j]) {
        clip.motion.translation(t, j) =
            offsets[j] + 0.1 * Vector3d(normal(*rng), normal(*rng), normal(*rng));
      }
    }
  }
  return clip;
}

TEST(FeaturesTest, RoundTripOnRandomRigsIsExact) {
  std::mt19937 rng(2026);
  for (int trial = 0; trial < 20; ++trial) {
    const int joints = std::uniform_int_distribution<int>(1, 30)(rng);
    const RandomClip clip = MakeRandomClip(&rng, joints, 60);
    const Motion back = RoundTrip(clip.skeleton, clip.motion);
    EXPECT_LT(MaxPositionError(clip.skeleton, clip.motion, back), 1e-9) << "trial " << trial;
  }
}

TEST(FeaturesTest, RoundTripOnLongClipIsExact) {
  std::mt19937 rng(5);
  const RandomClip clip = MakeRandomClip(&rng, 8, 20000);
  const Motion back = RoundTrip(clip.skeleton, clip.motion);
  EXPECT_LT(MaxPositionError(clip.skeleton, clip.motion, back), 1e-9);
}

TEST(FeaturesTest, RoundTripFromAnotherStartMovesTheWholeClipRigidly) {
  std::mt19937 rng(3);
  const RandomClip clip = MakeRandomClip(&rng, 6, 30);
  Result<DynamicFeatures> f = ComputeDynamicFeatures(clip.skeleton, clip.motion);
  ASSERT_TRUE(f.ok());
  const RootStart source = MotionRootStart(clip.motion);
  RootStart start;  // heading 0 at the origin
  Result<Motion> moved = OutputToMotion(clip.skeleton, DynamicToOutput(*f), start);
  ASSERT_TRUE(moved.ok());
  // Expected: the source clip turned by -heading0 about the vertical through its start.
  const WorldMotion a = ForwardKinematics(clip.skeleton, clip.motion);
  const WorldMotion b = ForwardKinematics(clip.skeleton, *moved);
  const Vector3d origin(source.ground_xz.x(), 0.0, source.ground_xz.y());
  for (size_t i = 0; i < a.positions.size(); ++i) {
    EXPECT_LT((Yaw(-source.heading) * (a.positions[i] - origin) - b.positions[i]).norm(), 1e-9);
  }
}

TEST(FeaturesTest, WindowCutFromTheMiddleDecodesExactly) {
  std::mt19937 rng(12);
  const RandomClip clip = MakeRandomClip(&rng, 7, 50);
  Result<DynamicFeatures> f = ComputeDynamicFeatures(clip.skeleton, clip.motion);
  ASSERT_TRUE(f.ok());
  const OutputFeatures all = DynamicToOutput(*f);
  const int first = 17, frames = 20;
  OutputFeatures window;
  window.Reset(frames, 7, kOutputFeatureDim, all.fps);
  std::copy(all.at(first, 0), all.at(first + frames, 0), window.values.begin());
  Result<Motion> decoded =
      OutputToMotion(clip.skeleton, window, MotionRootStart(clip.motion, first));
  ASSERT_TRUE(decoded.ok());
  const WorldMotion a = ForwardKinematics(clip.skeleton, clip.motion);
  const WorldMotion b = ForwardKinematics(clip.skeleton, *decoded);
  for (int t = 0; t < frames; ++t) {
    for (int j = 0; j < 7; ++j)
      EXPECT_LT((a.position(first + t, j) - b.position(t, j)).norm(), 1e-12);
  }
}

TEST(FeaturesTest, InfiniteContactSpeedLabelsByHeightAlone) {
  const Skeleton rig = MakeSkeleton({-1, 0}, {Vector3d::Zero(), Vector3d(0, -0.95, 0)});
  Motion m = Motion::RestPose(rig, 3, 30.0);
  for (int t = 0; t < 3; ++t) m.translation(t, 0) = Vector3d(0.2 * t, 1.0, 0);  // 6 heights/s
  FeatureOptions options;
  options.contact_speed = std::numeric_limits<double>::infinity();
  Result<DynamicFeatures> f = ComputeDynamicFeatures(rig, m, options);
  Result<DynamicFeatures> g = ComputeDynamicFeatures(rig, m);
  ASSERT_TRUE(f.ok() && g.ok());
  for (int t = 0; t < 3; ++t) {
    EXPECT_EQ(f->at(t, 1)[kFeatureC], 1.0);
    EXPECT_EQ(g->at(t, 1)[kFeatureC], 0.0);
  }
}

TEST(FeaturesTest, ExtractorReuseGivesIdenticalValues) {
  std::mt19937 rng(9);
  const RandomClip small = MakeRandomClip(&rng, 5, 10);
  const RandomClip large = MakeRandomClip(&rng, 12, 40);
  FeatureExtractor extractor;
  DynamicFeatures out;
  ASSERT_TRUE(extractor.Extract(large.skeleton, large.motion, &out).ok());
  ASSERT_TRUE(extractor.Extract(small.skeleton, small.motion, &out).ok());
  Result<DynamicFeatures> fresh = ComputeDynamicFeatures(small.skeleton, small.motion);
  ASSERT_TRUE(fresh.ok());
  EXPECT_EQ(out.values, fresh->values);
  EXPECT_EQ(out.num_frames, 10);
  EXPECT_EQ(out.num_joints, 5);
}

TEST(FeaturesTest, EmptyMotionAndShapeErrors) {
  const Skeleton rig = MakeSkeleton({-1, 0}, {Vector3d::Zero(), Vector3d(0, 1, 0)});
  Result<DynamicFeatures> empty = ComputeDynamicFeatures(rig, Motion::RestPose(rig, 0, 30.0));
  ASSERT_TRUE(empty.ok());
  EXPECT_TRUE(empty->values.empty());

  const Skeleton other =
      MakeSkeleton({-1, 0, 1}, {Vector3d::Zero(), Vector3d(0, 1, 0), Vector3d(0, 1, 0)});
  Result<DynamicFeatures> wrong = ComputeDynamicFeatures(other, Motion::RestPose(rig, 3, 30.0));
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.status().message().find("joints"), std::string::npos);

  Skeleton broken = other;
  broken.parents[1] = 2;  // a parent listed after its child
  Result<DynamicFeatures> cycle = ComputeDynamicFeatures(broken, Motion::RestPose(other, 3, 30.0));
  ASSERT_FALSE(cycle.ok());
  EXPECT_NE(cycle.status().message().find("'j1'"), std::string::npos);

  Motion bad_fps = Motion::RestPose(rig, 3, 30.0);
  bad_fps.fps = 0.0;
  EXPECT_FALSE(ComputeDynamicFeatures(rig, bad_fps).ok());

  Motion short_arrays = Motion::RestPose(rig, 3, 30.0);
  short_arrays.rotations.pop_back();
  EXPECT_FALSE(ComputeDynamicFeatures(rig, short_arrays).ok());

  EXPECT_EQ(MotionRootStart(Motion::RestPose(rig, 0, 30.0)).heading, 0.0);
  EXPECT_EQ(MotionRootStart(Motion::RestPose(rig, 3, 30.0), 3).ground_xz, Eigen::Vector2d::Zero());

  Result<DynamicFeatures> f = ComputeDynamicFeatures(rig, Motion::RestPose(rig, 3, 30.0));
  ASSERT_TRUE(f.ok());
  EXPECT_FALSE(OutputToMotion(rig, *f).ok());  // 26 values per joint, not 14
  EXPECT_FALSE(OutputToMotion(other, DynamicToOutput(*f)).ok());
  OutputFeatures truncated = DynamicToOutput(*f);
  truncated.values.resize(5);
  EXPECT_FALSE(OutputToMotion(rig, truncated).ok());
}

TEST(FeaturesTest, OutputToMotionAcceptsNonOrthonormal6D) {
  const Skeleton rig = MakeSkeleton({-1, 0}, {Vector3d::Zero(), Vector3d(0, 1, 0)});
  OutputFeatures out;
  out.Reset(1, 2, kOutputFeatureDim, 20.0);
  const double q[6] = {2.0, 0.1, 0.0, 0.3, 3.0, 0.0};  // scaled, skewed identity
  std::copy(q, q + 6, out.at(0, 0) + kOutputQ);
  std::copy(q, q + 6, out.at(0, 1) + kOutputQ);
  out.at(0, 0)[kOutputR + 3] = 0.7;
  Result<Motion> m = OutputToMotion(rig, out);
  ASSERT_TRUE(m.ok());
  for (const Quaterniond& r : m->rotations) EXPECT_NEAR(r.norm(), 1.0, 1e-12);
  EXPECT_NEAR(m->translation(0, 0).y(), 0.7, 1e-15);
}

TEST(FeaturesTest, StaticFeaturesOfAChain) {
  Skeleton rig = MakeSkeleton({-1, 0, 1, 0}, {Vector3d(5, 1, 5), Vector3d(0, 0.4, 0),
                                              Vector3d(0.1, 0.3, 0), Vector3d(-0.2, 0, 0)});
  const StaticFeatures s = ComputeStaticFeatures(rig);
  ASSERT_EQ(s.num_joints, 4);
  const std::vector<double> global{0, 0, 0, 0, 0.4, 0, 0.1, 0.7, 0, -0.2, 0, 0};
  ASSERT_EQ(s.global_position.size(), global.size());
  for (size_t i = 0; i < global.size(); ++i) EXPECT_NEAR(s.global_position[i], global[i], 1e-15);
  EXPECT_EQ(s.local_offset, (std::vector<double>{0, 0, 0, 0, 0.4, 0, 0.1, 0.3, 0, -0.2, 0, 0}));
  EXPECT_EQ(s.depth, (std::vector<int>{0, 1, 2, 1}));
  EXPECT_EQ(s.edge_source, (std::vector<int>{0, 1, 1, 2, 0, 3}));
  EXPECT_EQ(s.edge_target, (std::vector<int>{1, 0, 2, 1, 3, 0}));
  ASSERT_EQ(s.num_edges(), 6);
  ASSERT_EQ(s.edge_features.size(), 6u * kEdgeFeatureDim);
  EXPECT_EQ(s.edge_features[2 * 2 + 0], 2.0);  // edge 1 -> 2
  EXPECT_EQ(s.edge_features[2 * 2 + 1], 1.0 / 3.0);
  EXPECT_EQ(s.edge_features[2 * 5 + 0], 1.0);  // edge 3 -> 0
  EXPECT_EQ(s.edge_features[2 * 5 + 1], 0.5);

  const StaticFeatures single = ComputeStaticFeatures(MakeSkeleton({-1}, {Vector3d(1, 2, 3)}));
  EXPECT_EQ(single.num_edges(), 0);
  EXPECT_EQ(single.global_position, (std::vector<double>{0, 0, 0}));
}

TEST(FeaturesTest, FoldTranslationKeepsBoneDirectionAndChildOrientation) {
  // Chain root -> hip -> knee -> ankle; the knee's translation is animated, the target rig
  // has no translation channel on it.
  const Skeleton rig =
      MakeSkeleton({-1, 0, 1, 2, 1}, {Vector3d::Zero(), Vector3d(0.1, 0, 0), Vector3d(0, -0.4, 0),
                                      Vector3d(0, -0.4, 0), Vector3d(0, 0.3, 0)});
  std::mt19937 rng(4);
  std::normal_distribution<double> normal;
  Motion m = Motion::RestPose(rig, 5, 30.0);
  for (int t = 0; t < 5; ++t) {
    m.translation(t, 0) = Vector3d(0, 1, 0);
    for (int j = 0; j < 5; ++j) {
      m.rotation(t, j) =
          Quaterniond(1.0, 0.3 * normal(rng), 0.3 * normal(rng), 0.3 * normal(rng)).normalized();
    }
    m.translation(t, 2) = Vector3d(0.1 * normal(rng), -0.5, 0.1 * normal(rng));
  }
  Motion folded = m;
  ASSERT_TRUE(FoldTranslationsIntoParents(rig, {true, true, false, false, false}, &folded).ok());
  const WorldMotion a = ForwardKinematics(rig, m);
  const WorldMotion b = ForwardKinematics(rig, folded);
  for (int t = 0; t < 5; ++t) {
    EXPECT_EQ(folded.translation(t, 2), rig.offsets[2]);
    const Vector3d bone_a = a.position(t, 2) - a.position(t, 1);
    const Vector3d bone_b = b.position(t, 2) - b.position(t, 1);
    EXPECT_NEAR(bone_b.norm(), 0.4, 1e-12);
    EXPECT_NEAR(bone_a.normalized().dot(bone_b.normalized()), 1.0, 1e-12);
    EXPECT_LT((a.position(t, 1) - b.position(t, 1)).norm(), 1e-12);      // the hip itself stays
    EXPECT_LT(GeodesicAngle(a.rotation(t, 2), b.rotation(t, 2)), 1e-7);  // knee orientation kept
    EXPECT_LT(GeodesicAngle(a.rotation(t, 4), b.rotation(t, 4)), 1e-7);  // sibling orientation kept
    EXPECT_LT(GeodesicAngle(a.rotation(t, 3), b.rotation(t, 3)), 1e-7);
  }
  EXPECT_FALSE(FoldTranslationsIntoParents(rig, {true, false}, &folded).ok());
}

// ---- Real clips. ----

// The Bandai walk of examples/rigs in canonical form: exact round trip, and contact labels
// that follow the gait (toes planted about half the time, hips never).
TEST(FeaturesTest, CanonicalBandaiWalk) {
  Result<BvhFile> bvh =
      ReadBvhFile(std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs/human_bandai_walk.bvh");
  ASSERT_TRUE(bvh.ok()) << bvh.status().message();
  Result<CanonicalRig> rig = MakeCanonicalRig(bvh->skeleton, bvh->motion, RigProfile{});
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  const Motion motion = ToCanonical(*rig, bvh->motion, EstimateGroundLevel(*rig, bvh->motion));
  const Skeleton& skeleton = rig->skeleton;
  Result<DynamicFeatures> f = ComputeDynamicFeatures(skeleton, motion);
  ASSERT_TRUE(f.ok()) << f.status().message();
  Result<Motion> back = OutputToMotion(skeleton, DynamicToOutput(*f), MotionRootStart(motion));
  ASSERT_TRUE(back.ok());
  EXPECT_LT(MaxPositionError(skeleton, motion, *back), 1e-9);  // height 1

  auto contact_fraction = [&](const std::string& name) {
    const int j = skeleton.Find(name);
    EXPECT_GE(j, 0) << name;
    double sum = 0.0;
    for (int t = 0; t < f->num_frames; ++t) sum += f->at(t, std::max(j, 0))[kFeatureC];
    return sum / f->num_frames;
  };
  for (const char* toe : {"Toes_L", "Toes_R"}) {
    EXPECT_GT(contact_fraction(toe), 0.25) << toe;
    EXPECT_LT(contact_fraction(toe), 0.85) << toe;
  }
  EXPECT_EQ(contact_fraction("Hips"), 0.0);
  EXPECT_EQ(contact_fraction("Head"), 0.0);
  // Walking forward: the summed root displacement points ahead of the facing direction.
  double forward = 0.0, sideways = 0.0;
  for (int t = 1; t < f->num_frames; ++t) {
    sideways += f->at(t, 0)[kFeatureR + 1];
    forward += f->at(t, 0)[kFeatureR + 2];
  }
  EXPECT_GT(forward, 1.0);  // rig heights
  EXPECT_LT(std::abs(sideways), 0.5 * forward);
}

// ---- Real clips from the shared corpus (skipped without the shared data folder). ----

std::string SharedData() {
  const char* env = std::getenv("ANYRIG_SHARED_DIR");
  return std::string(env ? env : ANYRIG_SHARED_DIR) + "/data";
}

// Vertical extent of the first frame, End Sites included (a stand-in for the rig height).
double FirstFrameHeight(const Skeleton& skeleton, const Motion& motion) {
  const WorldMotion w = ForwardKinematics(skeleton, motion);
  double lo = 1e300, hi = -1e300;
  for (int j = 0; j < w.num_joints; ++j) {
    lo = std::min(lo, w.position(0, j).y());
    hi = std::max(hi, w.position(0, j).y());
  }
  for (int e = 0; e < w.num_end_sites; ++e) {
    lo = std::min(lo, w.end_site(0, e).y());
    hi = std::max(hi, w.end_site(0, e).y());
  }
  return hi - lo;
}

TEST(FeaturesTest, RoundTripOnRealClips) {
  const std::string root = SharedData();
  if (!std::filesystem::exists(root + "/manifest.jsonl"))
    GTEST_SKIP() << "no shared data at " << root;
  const char* files[] = {"bandai/ds1/dataset-1_bow_active_001.bvh", "cmu/02_01.bvh",
                         "quaternius/Alpaca__Gallop.bvh"};
  int clips = 0;
  for (const char* file : files) {
    const std::string path = root + "/" + file;
    if (!std::filesystem::exists(path)) continue;
    Result<BvhFile> bvh = ReadBvhFile(path);
    ASSERT_TRUE(bvh.ok()) << bvh.status().message();
    const Skeleton& rig = bvh->skeleton;
    Motion motion = bvh->motion;
    if (motion.num_frames > 400) {  // keep the unit test fast
      motion.num_frames = 400;
      motion.rotations.resize(400 * static_cast<size_t>(motion.num_joints));
      motion.translations.resize(400 * static_cast<size_t>(motion.num_joints));
    }
    const double height = FirstFrameHeight(rig, motion);
    ASSERT_GT(height, 0.0) << file;
    FeatureOptions options;
    options.height = height;
    const Motion back = RoundTrip(rig, motion, options);
    EXPECT_LT(MaxPositionError(rig, motion, back) / height, 1e-9) << file;
    const std::vector<bool> animated = AnimatedTranslationJoints(rig, motion, 0.01 * height);
    if (std::string(file).rfind("quaternius", 0) == 0) {
      // This clip moves inner joints by translation: the round trip above covers `t`.
      EXPECT_GT(std::count(animated.begin(), animated.end(), true), 0) << file;
    }
    ++clips;
  }
  EXPECT_GT(clips, 0);
}

}  // namespace
}  // namespace anyrig
