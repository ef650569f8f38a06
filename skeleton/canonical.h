// Canonical form for learning (DESIGN.md section 2): Y up, reference pose facing +Z, left = +X,
// lengths divided by the rig height, ground at y = 0, static ancestors of the motion root
// folded away, and the reference pose as the rest pose (all-identity rotations).
//
//   Result<CanonicalRig> rig = MakeCanonicalRig(bvh.skeleton, bvh.motion, profile);
//   double ground = EstimateGroundLevel(*rig, bvh.motion);
//   Motion canonical = ToCanonical(*rig, bvh.motion, ground);     // on rig->skeleton
//   Motion back = FromCanonical(*rig, canonical, ground);         // on bvh.skeleton, exact
//
// With source world transforms (Q_j, P_j), reference-pose world rotations R_j, the rotation C
// that takes the source axes to the canonical ones, height h and ground level g (along up):
//   canonical world rotation  C Q_j R_j^-1 C^-1      canonical world position  C (P_j - g up) / h
// which is exact and invertible frame by frame.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "skeleton/rest_pose.h"
#include "skeleton/rig_profile.h"
#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig {

struct CanonicalRig {
  std::string profile_name;
  Skeleton source;    // the rig as handed in
  Skeleton skeleton;  // canonical rig: joint k is source joint motion_root + k

  // Source index of the motion root (canonical joint 0). Source joints [0, motion_root) are
  // single-child ancestors, folded away; their local transforms in frame 0 of the motion
  // MakeCanonicalRig saw (rest pose without one) are here so FromCanonical can put them back.
  int motion_root = 0;
  std::vector<Eigen::Quaterniond> folded_rotations;  // [motion_root]
  std::vector<Eigen::Vector3d> folded_translations;  // [motion_root]

  Pose reference;                                   // source reference pose [J]
  std::string reference_source;                     // "rest", "frame 0", "pinned: <note>"
  std::vector<Eigen::Quaterniond> reference_world;  // R_j, source world frame [J]

  // Source-frame unit axes of the reference pose (right-handed: forward = left x up).
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  Eigen::Vector3d forward = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d left = Eigen::Vector3d::UnitX();
  std::string up_source;       // "profile", "legs", "default"
  std::string forward_source;  // "profile", "sides", "head-tail", "default"
  Eigen::Matrix3d source_to_canonical = Eigen::Matrix3d::Identity();  // C

  // Source units: the profile's pinned height, else the vertical extent of the reference pose
  // (End Sites included; a standing pose: at least a quarter of its length or width);
  // measured_height is always the vertical extent.
  double height = 1.0;
  double measured_height = 1.0;
  std::optional<double> cm_per_unit;
  // Joints (source indices) whose local translation is carried as animated (position channels
  // in the canonical skeleton).
  std::vector<bool> animated_translation;  // [J]
  // What the rig's profile could not say and was filled in (joints its pinned pose lacks).
  std::vector<std::string> warnings;
};

// A standing pose of a rig, comparable across rigs, derived from its motion: each joint's mean
// world rotation over the clip's frames (each frame turned about up to face as frame 0 does),
// with the bones of side chains below their first joint (arms, legs, a spider's leg segments)
// that hang or stand out sideways turned straight down, keeping their twist. Only world
// rotations and positions of the frames enter, so the pose, and the canonical features measured
// from it, are the same whatever the file's rest pose, up axis, unit, Euler orders and naming
// convention (side tokens and leg words must still be readable for up and facing).
// `known_up` (a profile's) replaces the detection. No frames: the rest pose, straightened.
struct StandingPose {
  Pose pose;                 // on the source skeleton
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  // "profile", else +Y or +Z by "ground" (the one along which the clip's lowest point stays
  // level) and "legs" (the vote of the frames' legs), or "default" (+Y)
  std::string up_source;
  std::string note;          // what it was made from (CanonicalRig::reference_source)
};
StandingPose DeriveStandingPose(const Skeleton& skeleton, const Motion& motion, int motion_root,
                                const std::optional<Eigen::Vector3d>& known_up = std::nullopt);

// The motion root of `skeleton` in `motion`: walking down from joint 0 through joints that are
// static (constant rotation and translation in every frame), have one child joint and no End
// Site, the first joint whose translation moves; joint 0 when the walk ends before one. With
// `pinned_name` set, that joint, checked to be reachable through single-child ancestors
// without End Sites that are static, or may move when the pinned joint has position channels
// (Bandai's run clips translate joint_Root): FromCanonical then returns the ancestors at
// their frame-0 transform (or along a FoldedTrack) and puts the rest into the motion root.
Result<int> FindMotionRoot(const Skeleton& skeleton, const Motion& motion,
                           const std::string& pinned_name = "");

// Pairs (left, right) of joints whose names differ only by a side token: Left/Right anywhere,
// or a separate L/R (Hand_L, CC_Base_L_Thigh, LThumb, lShldr, lhand/rhand).
std::vector<std::pair<int, int>> FindSidePairs(const Skeleton& skeleton);

// True when the BVH rest pose looks like a real pose of the rig: its bounding box is not
// degenerate, under 75% of the bone length lies along one axis line, and, where the rig has legs,
// they point down along the same axis as in frame 0 of `motion` (or along +Y/+Z when there is no
// motion) and it is not under 85% of frame 0's height (rigs without legs: not over 150% of frame
// 0's height along Y). Bandai (bones along X), Quaternius (bones along Y) and the CC3 rig fail; the
// CMU and Daz T-poses pass.
bool IsPlausibleRestPose(const Skeleton& skeleton, const Motion& motion);

// `motion` may have no frames (a rig file): then static means "as in the rest pose".
Result<CanonicalRig> MakeCanonicalRig(const Skeleton& source, const Motion& motion,
                                      const RigProfile& profile);

// Ground level of a clip, source units along rig.up: the 5th percentile over frames of the
// lowest joint or End Site of the canonical part of the rig (robust to a few frames that dip
// through the floor or leave it). Empty motion: the reference pose's lowest point.
double EstimateGroundLevel(const CanonicalRig& rig, const Motion& source_motion);

// Both throw std::invalid_argument when the motion's joint count does not fit the rig (a bug:
// motions come from the same file or from FromCanonical's partner).
// Source motion -> canonical motion (on rig.skeleton). `ground_level` as from
// EstimateGroundLevel, or known; it maps to y = 0.
Motion ToCanonical(const CanonicalRig& rig, const Motion& source_motion, double ground_level);
// Canonical motion -> source motion (on rig.source), the exact inverse of ToCanonical.
// The folded ancestors (source joints [0, rig.motion_root)) get their frame-0 transforms, or,
// where `folded_track` has the frame, its per-frame transforms: a track of rig.motion_root joints
// (FoldedTrack of the source clip), output frame t read from track frame t + folded_start. So an
// existing clip converts back exactly even where its static-looking handle moves (4 Bandai clips
// carry root motion on joint_Root), and a new motion gets the handle at rest.
Motion FromCanonical(const CanonicalRig& rig, const Motion& canonical_motion, double ground_level,
                     const Motion* folded_track = nullptr, int folded_start = 0);
// The local transforms of the folded ancestors in `source_motion`: a motion of rig.motion_root
// joints (no joints when nothing is folded).
Motion FoldedTrack(const CanonicalRig& rig, const Motion& source_motion);

// Where a canonical motion travels over the ground, [x, 0, z] in canonical units: the root's
// displacement minus the summed horizontal slide of the lowest leaf point (End Site or joint
// without children) from each frame to the next. A stance foot does not slide in captured
// locomotion, so this is the root's travel there; in an in-place loop (Quaternius) the root stays
// put and the stance feet slide backward, so it still points the way the creature walks.
Eigen::Vector3d EstimateGroundTravel(const Skeleton& canonical, const Motion& canonical_motion);

}  // namespace anyrig
