#include "skeleton/rotation.h"

#include <random>

#include <gtest/gtest.h>

namespace anyrig {
namespace {

TEST(RotationTest, ParsesEveryPermutationAndRejectsOthers) {
  for (const char* name : {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}) {
    auto order = ParseEulerOrder(name);
    ASSERT_TRUE(order.ok()) << name;
    EXPECT_EQ(EulerOrderName(*order), name);
  }
  EXPECT_FALSE(ParseEulerOrder("XXY").ok());
  EXPECT_FALSE(ParseEulerOrder("XY").ok());
  EXPECT_FALSE(ParseEulerOrder("ABC").ok());
}

TEST(RotationTest, SingleAxisMatchesHandComputedMatrix) {
  // 90 degrees about Z maps +X to +Y.
  const Eigen::Vector3d v = AxisRotation(2, 90.0) * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(v.x(), 0.0, 1e-12);
  EXPECT_NEAR(v.y(), 1.0, 1e-12);
  // ZXY order applies Z last to the vector: R = Rz * Rx * Ry.
  auto zxy = *ParseEulerOrder("ZXY");
  const Eigen::Quaterniond q = EulerToQuaternion({90.0, 90.0, 0.0}, zxy);
  // Rx(90) takes +Y to +Z, then Rz(90) leaves +Z alone.
  const Eigen::Vector3d y = q * Eigen::Vector3d::UnitY();
  EXPECT_NEAR((y - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
}

TEST(RotationTest, EulerRoundTripsForEveryOrder) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-179.0, 179.0), mid(-89.0, 89.0);
  for (const char* name : {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}) {
    const EulerOrder order = *ParseEulerOrder(name);
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d a(angle(rng), mid(rng), angle(rng));
      const Eigen::Quaterniond q = EulerToQuaternion(a, order);
      const Eigen::Vector3d back = QuaternionToEuler(q, order);
      EXPECT_NEAR((back - a).norm(), 0.0, 1e-7) << name;
    }
    // Gimbal lock: angles differ but the rotation must survive.
    const Eigen::Quaterniond locked = EulerToQuaternion({30.0, 90.0, 20.0}, order);
    EXPECT_LT(GeodesicAngle(EulerToQuaternion(QuaternionToEuler(locked, order), order), locked), 1e-6) << name;
  }
}

TEST(RotationTest, SixDRoundTripAndOrthogonalisation) {
  std::mt19937 rng(3);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Quaterniond q = Eigen::Quaterniond::UnitRandom();
    EXPECT_LT(GeodesicAngle(SixDToQuaternion(QuaternionTo6D(q)), q), 1e-9);
  }
  Vector6d noisy = QuaternionTo6D(Eigen::Quaterniond::Identity());
  noisy << 2.0, 0.1, 0.0, 0.0, 3.0, 0.0;  // scaled and skewed columns
  EXPECT_LT(GeodesicAngle(SixDToQuaternion(noisy), Eigen::Quaterniond::Identity()), 0.05);
  EXPECT_TRUE(SixDToQuaternion(Vector6d::Zero()).coeffs().allFinite());
}

TEST(RotationTest, HeadingOfPlusZIsZero) {
  EXPECT_NEAR(HeadingAngle(Eigen::Vector3d::UnitZ()), 0.0, 1e-12);
  EXPECT_NEAR(HeadingAngle(Eigen::Vector3d::UnitX()), M_PI / 2, 1e-12);
}

}  // namespace
}  // namespace anyrig
