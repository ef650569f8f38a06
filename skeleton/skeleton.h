// Skeleton (flat arrays, parents before children) and Motion (per-frame local transforms).
// These two types are what every other part of anyrig passes around.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "skeleton/status.h"

namespace anyrig {

// One BVH channel. Order inside a joint's channel list is kept exactly as read.
enum class Channel : std::uint8_t { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

const char* ChannelName(Channel c);  // "Xposition", ...
bool IsPositionChannel(Channel c);

// A terminal BVH "End Site": a point fixed to its parent joint.
struct EndSite {
  int parent = -1;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
};

// Joint hierarchy in depth-first order: parents[j] < j, parents[0] == -1, one root.
// Build it through Skeleton::Create so the invariants are checked once; treat it as immutable.
struct Skeleton {
  std::vector<std::string> names;               // [J], unique
  std::vector<int> parents;                     // [J], -1 for the root (joint 0)
  std::vector<Eigen::Vector3d> offsets;         // [J], rest OFFSET from the parent
  std::vector<std::vector<Channel>> channels;   // [J], BVH channel layout as read
  std::vector<EndSite> end_sites;               // End Sites, in file order

  int num_joints() const { return static_cast<int>(names.size()); }
  // True when the joint's channels include positions (its local translation may move).
  bool HasPositionChannels(int joint) const;
  // Children of `joint` in index order (computed; cheap for the sizes here).
  std::vector<int> Children(int joint) const;
  // Index of the joint with this exact name, or -1.
  int Find(const std::string& name) const;

  // Checks every invariant above; the message names the offending joint.
  Status Validate() const;
};

// Motion of one skeleton: local rotation and local translation of every joint at every frame.
// translations hold the joint's full local translation (the root's world position, the OFFSET
// for joints whose translation is not animated, the channel values where it is).
struct Motion {
  double fps = 30.0;
  int num_frames = 0;
  int num_joints = 0;
  std::vector<Eigen::Quaterniond> rotations;    // [T*J], unit quaternions, index t*J + j
  std::vector<Eigen::Vector3d> translations;    // [T*J], index t*J + j

  Eigen::Quaterniond& rotation(int t, int j) { return rotations[static_cast<size_t>(t) * num_joints + j]; }
  const Eigen::Quaterniond& rotation(int t, int j) const { return rotations[static_cast<size_t>(t) * num_joints + j]; }
  Eigen::Vector3d& translation(int t, int j) { return translations[static_cast<size_t>(t) * num_joints + j]; }
  const Eigen::Vector3d& translation(int t, int j) const { return translations[static_cast<size_t>(t) * num_joints + j]; }

  // A motion of `frames` frames in the skeleton's rest pose (identity rotations, OFFSET translations).
  static Motion RestPose(const Skeleton& skeleton, int frames, double fps);
};

}  // namespace anyrig
