#include "skeleton/rest_pose.h"

#include <stdexcept>
#include <string>

namespace anyrig {

Pose RestPose(const Skeleton& skeleton) {
  Pose pose;
  pose.rotations.assign(skeleton.num_joints(), Eigen::Quaterniond::Identity());
  pose.translations = skeleton.offsets;
  return pose;
}

Pose PoseAtFrame(const Motion& motion, int frame) {
  if (frame < 0 || frame >= motion.num_frames) {
    throw std::out_of_range("PoseAtFrame: frame " + std::to_string(frame) + " of " +
                            std::to_string(motion.num_frames));
  }
  Pose pose;
  pose.rotations.resize(motion.num_joints);
  pose.translations.resize(motion.num_joints);
  for (int j = 0; j < motion.num_joints; ++j) {
    pose.rotations[j] = motion.rotation(frame, j);
    pose.translations[j] = motion.translation(frame, j);
  }
  return pose;
}

namespace {

// World rotations and positions of a pose, [J] each.
void PoseWorld(const Skeleton& skeleton, const Pose& pose,
               std::vector<Eigen::Quaterniond>* rotations,
               std::vector<Eigen::Vector3d>* positions) {
  const int n = skeleton.num_joints();
  rotations->resize(n);
  positions->resize(n);
  for (int j = 0; j < n; ++j) {
    const int p = skeleton.parents[j];
    const Eigen::Quaterniond local = pose.rotations[j].normalized();
    if (p < 0) {
      (*rotations)[j] = local;
      (*positions)[j] = pose.translations[j];
    } else {
      (*rotations)[j] = ((*rotations)[p] * local).normalized();
      (*positions)[j] = (*positions)[p] + (*rotations)[p] * pose.translations[j];
    }
  }
}

}  // namespace

std::vector<Eigen::Vector3d> PosePoints(const Skeleton& skeleton, const Pose& pose) {
  std::vector<Eigen::Quaterniond> rotations;
  std::vector<Eigen::Vector3d> points;
  PoseWorld(skeleton, pose, &rotations, &points);
  for (const EndSite& site : skeleton.end_sites) {
    points.push_back(points[site.parent] + rotations[site.parent] * site.offset);
  }
  return points;
}

Result<RebasedRig> RebasedRig::Create(const Skeleton& source, const Pose& reference) {
  const int n = source.num_joints();
  if (reference.num_joints() != n || static_cast<int>(reference.translations.size()) != n) {
    return Status::Error("reference pose has " + std::to_string(reference.num_joints()) +
                         " joints, the skeleton " + std::to_string(n));
  }
  for (int j = 0; j < n; ++j) {
    if (!reference.rotations[j].coeffs().allFinite() || reference.rotations[j].norm() < 1e-9 ||
        !reference.translations[j].allFinite()) {
      return Status::Error("reference pose of joint '" + source.names[j] +
                           "' is not a finite rotation and translation");
    }
  }
  RebasedRig rig;
  rig.source_ = source;
  rig.reference_ = reference;
  std::vector<Eigen::Vector3d> positions;
  PoseWorld(source, reference, &rig.reference_world_, &positions);
  rig.rebased_ = source;
  for (int j = 0; j < n; ++j) {
    const int p = source.parents[j];
    // The root keeps its reference position as its rest offset (it has no parent bone).
    rig.rebased_.offsets[j] = p < 0 ? positions[j] : Eigen::Vector3d(positions[j] - positions[p]);
  }
  for (EndSite& site : rig.rebased_.end_sites) {
    site.offset = rig.reference_world_[site.parent] * site.offset;
  }
  return rig;
}

Motion RebasedRig::ToRebased(const Motion& source_motion) const {
  const int n = source_.num_joints();
  if (source_motion.num_joints != n) {
    throw std::invalid_argument("ToRebased: motion has " +
                                std::to_string(source_motion.num_joints) + " joints, the rig " +
                                std::to_string(n));
  }
  Motion out = source_motion;
  std::vector<Eigen::Quaterniond> world(n), rebased_world(n);
  for (int t = 0; t < source_motion.num_frames; ++t) {
    for (int j = 0; j < n; ++j) {
      const int p = source_.parents[j];
      world[j] = p < 0 ? source_motion.rotation(t, j) : world[p] * source_motion.rotation(t, j);
      rebased_world[j] = world[j] * reference_world_[j].conjugate();
      if (p < 0) {
        out.rotation(t, j) = rebased_world[j].normalized();
      } else {
        out.rotation(t, j) = (rebased_world[p].conjugate() * rebased_world[j]).normalized();
        out.translation(t, j) = reference_world_[p] * source_motion.translation(t, j);
      }
    }
  }
  return out;
}

Motion RebasedRig::FromRebased(const Motion& rebased_motion) const {
  const int n = source_.num_joints();
  if (rebased_motion.num_joints != n) {
    throw std::invalid_argument("FromRebased: motion has " +
                                std::to_string(rebased_motion.num_joints) + " joints, the rig " +
                                std::to_string(n));
  }
  Motion out = rebased_motion;
  std::vector<Eigen::Quaterniond> world(n), rebased_world(n);
  for (int t = 0; t < rebased_motion.num_frames; ++t) {
    for (int j = 0; j < n; ++j) {
      const int p = source_.parents[j];
      rebased_world[j] =
          p < 0 ? rebased_motion.rotation(t, j) : rebased_world[p] * rebased_motion.rotation(t, j);
      world[j] = rebased_world[j] * reference_world_[j];
      if (p < 0) {
        out.rotation(t, j) = world[j].normalized();
      } else {
        out.rotation(t, j) = (world[p].conjugate() * world[j]).normalized();
        out.translation(t, j) = reference_world_[p].conjugate() * rebased_motion.translation(t, j);
      }
    }
  }
  return out;
}

}  // namespace anyrig
