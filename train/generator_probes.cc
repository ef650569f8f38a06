#include "train/generator_probes.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <vector>

#include "skeleton/canonical.h"
#include "skeleton/kinematics.h"

namespace anyrig::train {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The first (left, right) side pair whose names hold a word of `words` (tried in order) and
// none of `unless`; (-1, -1) when there is none.
std::pair<int, int> NamedSidePair(const Skeleton& s, std::initializer_list<const char*> words,
                                  std::initializer_list<const char*> unless) {
  const auto pairs = FindSidePairs(s);
  for (const char* word : words) {
    for (const auto& [l, r] : pairs) {
      const std::string n = Lower(s.names[l]);
      bool excluded = false;
      for (const char* u : unless) excluded = excluded || n.find(u) != std::string::npos;
      if (n.find(word) != std::string::npos && !excluded) return {l, r};
    }
  }
  return {-1, -1};
}

// The root's heading (yaw of its facing, +Z at rest; positive toward +X) at every frame,
// unwrapped so that turns add up.
std::vector<double> Headings(const WorldMotion& w) {
  std::vector<double> out;
  for (int t = 0; t < w.num_frames; ++t) {
    const Eigen::Vector3d f = w.rotation(t, 0) * Eigen::Vector3d::UnitZ();
    double yaw = std::atan2(f.x(), f.z());
    if (!out.empty()) {
      while (yaw - out.back() > M_PI) yaw -= 2 * M_PI;
      while (yaw - out.back() < -M_PI) yaw += 2 * M_PI;
    }
    out.push_back(yaw);
  }
  return out;
}

}  // namespace

Result<MotionProbe> MeasureMotion(const pipeline::PreparedRig& rig, const Motion& motion) {
  if (motion.num_frames < 2) return Status::Error(rig.name + ": fewer than 2 frames to measure");
  if (motion.num_joints != rig.source.num_joints()) {
    return Status::Error(rig.name + ": the motion does not fit the rig");
  }
  const Motion canonical = ToCanonical(rig.canonical, motion, rig.ground_level);
  const Skeleton& s = rig.canonical.skeleton;
  const WorldMotion w = ForwardKinematics(s, canonical);
  const int T = w.num_frames;
  const double seconds = (T - 1) / motion.fps;
  MotionProbe p;
  const Eigen::Vector3d d = w.position(T - 1, 0) - w.position(0, 0);
  p.root_speed = std::hypot(d.x(), d.z()) / seconds;
  p.forward = std::hypot(d.x(), d.z()) > 1e-9 ? d.z() / std::hypot(d.x(), d.z()) : 0;
  std::vector<double> lowest;
  for (int t = 0; t < T; ++t) {
    double low = w.position(t, 0).y();
    for (int j = 0; j < w.num_joints; ++j) low = std::min(low, w.position(t, j).y());
    lowest.push_back(low);
  }
  std::nth_element(lowest.begin(), lowest.begin() + T / 2, lowest.end());
  p.ground = lowest[T / 2];
  std::vector<double> heights;
  for (int t = 0; t < T; ++t) heights.push_back(w.position(t, 0).y());
  std::vector<double> sorted = heights;
  std::nth_element(sorted.begin(), sorted.begin() + T / 2, sorted.end());
  p.root_lift = *std::max_element(heights.begin(), heights.end()) - sorted[T / 2];
  const auto [left, right] = NamedSidePair(s, {"hand", "wrist"}, {"thumb", "index", "finger"});
  auto lift = [&](int j) {
    double top = w.position(0, j).y();
    for (int t = 0; t < T; ++t) top = std::max(top, w.position(t, j).y());
    return top - w.position(0, j).y();
  };
  if (left >= 0) {
    p.left_hand_lift = lift(left);
    p.right_hand_lift = lift(right);
  }
  const auto [left_foot, right_foot] = NamedSidePair(s, {"foot", "ankle", "toe"}, {"index"});
  if (left_foot >= 0) {
    p.left_foot_lift = lift(left_foot);
    p.right_foot_lift = lift(right_foot);
  }
  const std::vector<double> yaw = Headings(w);
  const int quarter = std::max(1, T / 4);
  double first = 0, last = 0;
  for (int t = 0; t < quarter; ++t) first += yaw[t] / quarter, last += yaw[T - 1 - t] / quarter;
  p.heading_change = (last - first) * 180 / M_PI;
  // the root's height above the lowest point of the rest (reference) pose
  const WorldMotion rest = RestPoseWorld(s);
  double rest_low = rest.position(0, 0).y();
  for (const Eigen::Vector3d& q : rest.positions) rest_low = std::min(rest_low, q.y());
  for (const Eigen::Vector3d& q : rest.end_sites) rest_low = std::min(rest_low, q.y());
  const double standing = rest.position(0, 0).y() - rest_low;
  if (standing > 1e-6) {
    p.root_height_min = *std::min_element(heights.begin(), heights.end()) / standing;
    p.root_height_median = sorted[T / 2] / standing;
    const int tenth = std::max(1, T / 10);
    double end = 0;
    for (int t = T - tenth; t < T; ++t) end += heights[t] / tenth;
    p.root_height_end = end / standing;
  }
  double angle = 0;
  int n = 0;
  for (int t = 0; t + 1 < T; ++t) {
    for (int j = 1; j < s.num_joints(); ++j) {
      angle += canonical.rotation(t, j).angularDistance(canonical.rotation(t + 1, j));
      ++n;
    }
  }
  p.joint_speed = n > 0 ? angle / n * motion.fps : 0;
  return p;
}

}  // namespace anyrig::train
