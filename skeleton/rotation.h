// Rotation conventions used everywhere in anyrig.
// BVH Euler channels "Zrotation Xrotation Yrotation" mean R = Rz(a0) * Rx(a1) * Ry(a2): the
// listed order, each a right-handed rotation about the parent-frame axis, angles in degrees.
#pragma once

#include <array>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "skeleton/status.h"

namespace anyrig {

using Vector6d = Eigen::Matrix<double, 6, 1>;

// Three distinct axes 0=X, 1=Y, 2=Z in the order they are applied (left to right).
using EulerOrder = std::array<int, 3>;

// Parses "ZXY" (case-insensitive); an error for anything but a permutation of X, Y, Z.
Result<EulerOrder> ParseEulerOrder(const std::string& text);
std::string EulerOrderName(const EulerOrder& order);  // "ZXY"

// degrees[i] is the angle about axis order[i].
Eigen::Quaterniond EulerToQuaternion(const Eigen::Vector3d& degrees, const EulerOrder& order);
// Inverse of EulerToQuaternion: angles in (-180, 180], middle angle in [-90, 90].
Eigen::Vector3d QuaternionToEuler(const Eigen::Quaterniond& q, const EulerOrder& order);
// Rotation about one axis (0=X, 1=Y, 2=Z) by `degrees`.
Eigen::Quaterniond AxisRotation(int axis, double degrees);

// 6D representation: first two columns of the rotation matrix, column-major [c0; c1].
Vector6d QuaternionTo6D(const Eigen::Quaterniond& q);
// Gram-Schmidt back to a rotation; robust to non-orthonormal input (network outputs).
Eigen::Quaterniond SixDToQuaternion(const Vector6d& v);

// Angle (radians, [0, pi]) of a^-1 b.
double GeodesicAngle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// Yaw (radians) about +Y of the direction `forward` projected on the ground (atan2(x, z)):
// 0 when it points along +Z.
double HeadingAngle(const Eigen::Vector3d& forward);

}  // namespace anyrig
