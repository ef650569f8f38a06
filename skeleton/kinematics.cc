#include "skeleton/kinematics.h"

namespace anyrig {

WorldMotion ForwardKinematics(const Skeleton& skeleton, const Motion& motion) {
  WorldMotion w;
  w.num_frames = motion.num_frames;
  w.num_joints = skeleton.num_joints();
  w.num_end_sites = static_cast<int>(skeleton.end_sites.size());
  const size_t tj = static_cast<size_t>(w.num_frames) * w.num_joints;
  w.positions.resize(tj);
  w.rotations.resize(tj);
  w.end_sites.resize(static_cast<size_t>(w.num_frames) * w.num_end_sites);
  for (int t = 0; t < w.num_frames; ++t) {
    const size_t base = static_cast<size_t>(t) * w.num_joints;
    for (int j = 0; j < w.num_joints; ++j) {
      const int p = skeleton.parents[j];
      const Eigen::Quaterniond& local_r = motion.rotation(t, j);
      const Eigen::Vector3d& local_t = motion.translation(t, j);
      if (p < 0) {
        w.rotations[base + j] = local_r;
        w.positions[base + j] = local_t;
      } else {
        w.rotations[base + j] = w.rotations[base + p] * local_r;
        w.positions[base + j] = w.positions[base + p] + w.rotations[base + p] * local_t;
      }
    }
    for (int e = 0; e < w.num_end_sites; ++e) {
      const EndSite& site = skeleton.end_sites[e];
      w.end_sites[static_cast<size_t>(t) * w.num_end_sites + e] =
          w.positions[base + site.parent] + w.rotations[base + site.parent] * site.offset;
    }
  }
  return w;
}

WorldMotion RestPoseWorld(const Skeleton& skeleton) {
  return ForwardKinematics(skeleton, Motion::RestPose(skeleton, 1, 30.0));
}

}  // namespace anyrig
