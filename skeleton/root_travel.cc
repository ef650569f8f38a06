#include "skeleton/root_travel.h"

#include <algorithm>
#include <vector>

#include "skeleton/kinematics.h"

namespace anyrig {
namespace {

// Per-frame horizontal slide of the stance feet from frame t to t + 1, [T - 1].
std::vector<Eigen::Vector2d> StanceSlide(const Skeleton& skeleton, const Motion& motion,
                                         const RootTravelOptions& o) {
  const WorldMotion world = ForwardKinematics(skeleton, motion);
  const int n = world.num_joints;
  auto point = [&](int t, int i) -> const Eigen::Vector3d& {
    return i < n ? world.position(t, i) : world.end_site(t, i - n);
  };
  std::vector<int> leaves;
  for (int j = 0; j < n; ++j) {
    if (skeleton.Children(j).empty()) leaves.push_back(j);
  }
  for (int e = 0; e < world.num_end_sites; ++e) leaves.push_back(n + e);
  std::vector<Eigen::Vector2d> slide;
  if (leaves.empty() || world.num_frames < 2) return slide;
  for (int t = 0; t + 1 < world.num_frames; ++t) {
    double lowest = point(t, leaves[0]).y();
    for (int i : leaves) lowest = std::min(lowest, point(t, i).y());
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    int count = 0;
    for (int i : leaves) {
      if (point(t, i).y() > lowest + o.stance_band) continue;
      const Eigen::Vector3d d = point(t + 1, i) - point(t, i);
      sum += Eigen::Vector2d(d.x(), d.z());
      ++count;
    }
    slide.push_back(sum / count);
  }
  return slide;
}

// The lowest foot is not always in stance: it may be landing, or a low tail may swing, and
// then it moves forward. A stance foot of a loop that faces +Z (the canonical forward) slides
// backward, so the travel per frame is the median of the backward slides, and a loop of one
// gait moves at about one speed. [x, z]; zero when no frame slides backward.
Eigen::Vector2d ForwardTravelPerFrame(const Skeleton& skeleton, const Motion& motion,
                                      const RootTravelOptions& o) {
  std::vector<Eigen::Vector2d> backward;
  for (const Eigen::Vector2d& s : StanceSlide(skeleton, motion, o)) {
    if (s.y() < 0) backward.push_back(-s);
  }
  if (backward.size() * 3 < std::max<size_t>(1, motion.num_frames - 1)) {
    return Eigen::Vector2d::Zero();  // under a third of the frames: no stance phase to follow
  }
  std::vector<double> xs, zs;
  for (const Eigen::Vector2d& s : backward) {
    xs.push_back(s.x());
    zs.push_back(s.y());
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  return {median(xs), median(zs)};
}

}  // namespace

bool IsInPlaceLocomotion(const Skeleton& canonical, const Motion& motion,
                         const RootTravelOptions& o) {
  if (motion.num_frames < 2 || motion.num_joints != canonical.num_joints()) return false;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (int t = 0; t < motion.num_frames; ++t) {
    mean += Eigen::Vector2d(motion.translation(t, 0).x(), motion.translation(t, 0).z());
  }
  mean /= motion.num_frames;
  for (int t = 0; t < motion.num_frames; ++t) {
    const Eigen::Vector2d p(motion.translation(t, 0).x(), motion.translation(t, 0).z());
    if ((p - mean).norm() > o.max_root_extent) return false;
  }
  return ForwardTravelPerFrame(canonical, motion, o).norm() * motion.fps >= o.min_slide_speed;
}

Motion AddRootTravel(const Skeleton& canonical, const Motion& motion, const RootTravelOptions& o) {
  Motion out = motion;
  const Eigen::Vector2d step = ForwardTravelPerFrame(canonical, motion, o);
  for (int t = 1; t < out.num_frames; ++t) {
    Eigen::Vector3d& root = out.translation(t, 0);
    root.x() += step.x() * t;
    root.z() += step.y() * t;
  }
  return out;
}

}  // namespace anyrig
