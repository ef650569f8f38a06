// Rest-pose re-basing (DESIGN.md section 2): re-express a rig so that a chosen reference pose
// becomes its rest pose, exactly and reversibly.
//
// With W_j,t the world rotation of joint j at frame t and W_j^ref its world rotation in the
// reference pose, the re-based rig has
//   offsets'      o'_j = P^ref_j - P^ref_parent          (bone vectors of the reference pose)
//   rotations     W'_j,t = W_j,t (W_j^ref)^-1,  L'_j,t = W'_parent,t^-1 W'_j,t
//   translations  p'_j,t = W_parent^ref p_j,t           (the root's stays its world position)
//   End Sites     e' = W_parent^ref e
// so every joint and End Site has the same world position at every frame, and the reference
// pose is the all-identity pose of the new rig.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig {

// Local rotation and translation of every joint: one frame of a Motion. [J] each.
struct Pose {
  std::vector<Eigen::Quaterniond> rotations;
  std::vector<Eigen::Vector3d> translations;

  int num_joints() const { return static_cast<int>(rotations.size()); }
};

// Identity rotations, OFFSET translations.
Pose RestPose(const Skeleton& skeleton);
// Frame `frame` of `motion`; throws std::out_of_range outside [0, num_frames).
Pose PoseAtFrame(const Motion& motion, int frame);
// World positions of the joints then the End Sites of `pose`: [J + E].
std::vector<Eigen::Vector3d> PosePoints(const Skeleton& skeleton, const Pose& pose);

class RebasedRig {
 public:
  // Errors when the pose does not fit the skeleton or holds a non-finite value.
  static Result<RebasedRig> Create(const Skeleton& source, const Pose& reference);

  const Skeleton& source() const { return source_; }
  // Same names, parents, channels and End Site count as the source; offsets and End Site
  // offsets are the reference pose's bone vectors in the world frame.
  const Skeleton& rebased() const { return rebased_; }
  const Pose& reference() const { return reference_; }
  // W_j^ref, [J].
  const std::vector<Eigen::Quaterniond>& reference_world_rotations() const {
    return reference_world_;
  }

  // Source motion -> the same motion on the re-based rig (world positions unchanged). Both
  // directions throw std::invalid_argument on a motion with another joint count.
  Motion ToRebased(const Motion& source_motion) const;
  // The exact inverse: a motion on the re-based rig -> the source rig's own conventions.
  Motion FromRebased(const Motion& rebased_motion) const;

 private:
  Skeleton source_;
  Skeleton rebased_;
  Pose reference_;
  std::vector<Eigen::Quaterniond> reference_world_;  // [J]
};

}  // namespace anyrig
