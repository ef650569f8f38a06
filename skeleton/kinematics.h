// Forward kinematics: world transforms of every joint and End Site at every frame.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "skeleton/skeleton.h"

namespace anyrig {

struct WorldMotion {
  int num_frames = 0;
  int num_joints = 0;
  int num_end_sites = 0;
  std::vector<Eigen::Vector3d> positions;      // [T*J]
  std::vector<Eigen::Quaterniond> rotations;   // [T*J] world rotation of each joint frame
  std::vector<Eigen::Vector3d> end_sites;      // [T*E] world position of each End Site

  const Eigen::Vector3d& position(int t, int j) const { return positions[static_cast<size_t>(t) * num_joints + j]; }
  const Eigen::Quaterniond& rotation(int t, int j) const { return rotations[static_cast<size_t>(t) * num_joints + j]; }
  const Eigen::Vector3d& end_site(int t, int e) const { return end_sites[static_cast<size_t>(t) * num_end_sites + e]; }
};

// world_j = world_parent * Translate(translation_j) * Rotate(rotation_j).
WorldMotion ForwardKinematics(const Skeleton& skeleton, const Motion& motion);

// World positions of joints and End Sites in the rest pose (rotations identity, root at its OFFSET).
WorldMotion RestPoseWorld(const Skeleton& skeleton);

}  // namespace anyrig
