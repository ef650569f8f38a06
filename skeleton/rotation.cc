#include "skeleton/rotation.h"

#include <algorithm>
#include <cctype>
#include <cmath>

namespace anyrig {
namespace {
constexpr double kDegToRad = M_PI / 180.0;
constexpr double kRadToDeg = 180.0 / M_PI;
}  // namespace

Result<EulerOrder> ParseEulerOrder(const std::string& text) {
  if (text.size() != 3) return Status::Error("Euler order must be three letters like ZXY, got '" + text + "'");
  EulerOrder order{};
  bool used[3] = {false, false, false};
  for (int i = 0; i < 3; ++i) {
    const char c = static_cast<char>(std::toupper(static_cast<unsigned char>(text[i])));
    if (c < 'X' || c > 'Z') return Status::Error("Euler order must use only X, Y, Z, got '" + text + "'");
    const int axis = c - 'X';
    if (used[axis]) return Status::Error("Euler order repeats an axis: '" + text + "'");
    used[axis] = true;
    order[i] = axis;
  }
  return order;
}

std::string EulerOrderName(const EulerOrder& order) {
  std::string s;
  for (int a : order) s += static_cast<char>('X' + a);
  return s;
}

Eigen::Quaterniond AxisRotation(int axis, double degrees) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(degrees * kDegToRad, Eigen::Vector3d::Unit(axis)));
}

Eigen::Quaterniond EulerToQuaternion(const Eigen::Vector3d& degrees, const EulerOrder& order) {
  return (AxisRotation(order[0], degrees[0]) * AxisRotation(order[1], degrees[1]) *
          AxisRotation(order[2], degrees[2]))
      .normalized();
}

Eigen::Vector3d QuaternionToEuler(const Eigen::Quaterniond& q, const EulerOrder& order) {
  // R = Ri(a) Rj(b) Rk(c) for distinct axes i, j, k; e = +1 for cyclic orders (XYZ, YZX, ZXY).
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  const int i = order[0], j = order[1], k = order[2];
  const double e = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  const double sb = std::clamp(e * r(i, k), -1.0, 1.0);
  double a, b, c;
  b = std::asin(sb);
  if (std::abs(sb) < 1.0 - 1e-12) {
    a = std::atan2(-e * r(j, k), r(k, k));
    c = std::atan2(-e * r(i, j), r(i, i));
  } else {
    // Gimbal lock: only a +/- c is defined; put it all in a.
    c = 0.0;
    a = std::atan2(e * r(k, j), r(j, j));
  }
  return Eigen::Vector3d(a, b, c) * kRadToDeg;
}

Vector6d QuaternionTo6D(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d r = q.toRotationMatrix();
  Vector6d v;
  v << r.col(0), r.col(1);
  return v;
}

Eigen::Quaterniond SixDToQuaternion(const Vector6d& v) {
  Eigen::Vector3d a = v.head<3>(), b = v.tail<3>();
  if (a.norm() < 1e-12) a = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d c0 = a.normalized();
  Eigen::Vector3d c1 = b - c0.dot(b) * c0;
  if (c1.norm() < 1e-12) c1 = c0.unitOrthogonal();
  c1.normalize();
  Eigen::Matrix3d r;
  r.col(0) = c0;
  r.col(1) = c1;
  r.col(2) = c0.cross(c1);
  return Eigen::Quaterniond(r).normalized();
}

double GeodesicAngle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const double d = std::abs(a.normalized().dot(b.normalized()));
  return 2.0 * std::acos(std::min(1.0, d));
}

double HeadingAngle(const Eigen::Vector3d& forward) { return std::atan2(forward.x(), forward.z()); }

}  // namespace anyrig
