// Rig profiles: what anyrig knows about one rig beyond its BVH file (unit, axes, the motion
// root, the reference pose), one YAML file each under configs/rigs/. Unknown keys are errors
// naming the dotted key path and the file.
//
//   name: bandai
//   match:                        # one rule, or a list of alternative rules
//     root: joint_Root            # root joint name
//     joints: 22                  # joint count (0 or absent: any)
//     names: [Hips, UpperArm_L]   # joints that must exist
//     rest_extent: [0.45, 4.62, 1.01]   # optional rest-pose bounding box (source units),
//     extent_tolerance: 0.01            # relative tolerance (default 0.01)
//   cm_per_unit: 1.0              # absent: unknown
//   height: 145.4                 # optional, source units: pins the rig height (files of one
//                                 # rig can disagree on End Sites, the scale must not)
//   up: +Y                        # optional override (+X, -X, +Y, ..., or [x, y, z])
//   forward: +Z                   # optional override, in the reference pose's world frame
//   motion_root: Hips             # optional; absent: detected from the motion
//   reference_pose:
//     from: pinned                # auto (default) | rest | frame | pinned
//     frame: 0                    # for `frame`: frame of the motion handed in
//     note: "walk_active_001.bvh frame 0"   # where a pinned pose came from
//     euler_order: ZXY            # order of the pinned angles (degrees)
//     rotations: {Hips: [a0, a1, a2], ...}  # every joint of the rig
//     translations: {Hips: [x, y, z], ...} # optional; absent joints use their OFFSET
#pragma once

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "skeleton/rest_pose.h"
#include "skeleton/rotation.h"
#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig {

// One way a BVH hierarchy is recognised. Every field that is set must hold.
struct RigMatchRule {
  std::string root;    // empty: any
  int num_joints = 0;  // 0: any
  std::vector<std::string> joint_names;
  std::optional<Eigen::Vector3d> rest_extent;
  double extent_tolerance = 0.01;

  bool Matches(const Skeleton& skeleton) const;
  // How much the rule says (more criteria = more specific); used to pick among matches.
  int Specificity() const;
};

enum class ReferencePoseKind {
  kAuto,    // rest pose where plausible (see IsPlausibleRestPose), else frame 0
  kRest,    // the BVH rest pose (all rotations zero)
  kFrame,   // frame `frame` of the motion handed in
  kPinned,  // the per-joint angles stored in the profile (same for every clip of the rig)
  // A standing pose derived from the motion (StandingReferencePose in canonical.h): the same
  // for a clip whatever the file's rest pose, axes, unit, Euler orders and naming convention.
  kStanding,
};
const char* ReferencePoseKindName(ReferencePoseKind kind);

struct ReferencePoseSpec {
  ReferencePoseKind kind = ReferencePoseKind::kAuto;
  int frame = 0;
  std::string note;
  EulerOrder euler_order = {2, 0, 1};  // ZXY
  std::map<std::string, Eigen::Vector3d> rotations_deg;
  std::map<std::string, Eigen::Vector3d> translations;
  // A pinned pose that a standing derivation made (the corpus pools one per rig): the rig is
  // measured as a standing pose is (MakeCanonicalRig). Not read from or written to YAML.
  bool derived_standing = false;
};

struct RigProfile {
  std::string name = "default";
  std::string file;  // where it was loaded from; empty for built-in profiles
  std::vector<RigMatchRule> match;
  std::optional<double> cm_per_unit;
  std::optional<double> height;            // source units; absent: measured
  std::optional<Eigen::Vector3d> up;       // unit vector in source coordinates
  std::optional<Eigen::Vector3d> forward;  // unit vector, reference-pose world frame
  std::string motion_root;                 // empty: detected
  ReferencePoseSpec reference_pose;

  bool Matches(const Skeleton& skeleton) const;
};

// The profile of a rig nobody described: axes detected, reference pose auto, unit unknown.
RigProfile DefaultRigProfile();
// The profile as the standing intake (tokenizer data.reference "standing") uses it: its
// motion root, unit and up axis, with the reference pose derived from the motion
// (ReferencePoseKind::kStanding) and the facing and height measured in it. Of
// DefaultRigProfile(): a user's rig as it arrives.
RigProfile StandingIntake(const RigProfile& profile = DefaultRigProfile());

// `name` is used in error messages in place of a path.
Result<RigProfile> ParseRigProfile(const std::string& yaml_text, const std::string& name);
Result<RigProfile> LoadRigProfile(const std::string& path);
// Every *.yaml / *.yml file in `folder`, sorted by file name; names must be unique.
Result<std::vector<RigProfile>> LoadRigProfiles(const std::string& folder);
// YAML text that ParseRigProfile reads back to the same profile (angles to 1e-10 degrees).
std::string RigProfileToYaml(const RigProfile& profile);

// The most specific profile whose match rules accept the skeleton (ties: first in the
// list), or nullptr.
const RigProfile* FindRigProfile(const std::vector<RigProfile>& profiles, const Skeleton& skeleton);
// The profile named `name`, or nullptr.
const RigProfile* FindRigProfileByName(const std::vector<RigProfile>& profiles,
                                       const std::string& name);

// Bounding-box extent [x, y, z] of the rest pose (joints and End Sites), source units.
Eigen::Vector3d RestExtent(const Skeleton& skeleton);

// The pose a spec pins, resolved on `skeleton` (and `motion` for kFrame). kAuto is resolved by
// the caller (canonical.h) because it needs the geometry tests. Errors name the joint.
// Joints of the rig the pinned pose lacks keep their rest rotation, with a line in `warnings`.
Result<Pose> ResolvePinnedOrFramePose(const ReferencePoseSpec& spec, const Skeleton& skeleton,
                                      const Motion& motion,
                                      std::vector<std::string>* warnings = nullptr);
// A spec of kind kPinned holding `pose` (angles in `order`); translations are stored only
// where they leave the joint's OFFSET (by more than 1e-6 of the largest offset).
ReferencePoseSpec PinPose(const Skeleton& skeleton, const Pose& pose, const EulerOrder& order,
                          const std::string& note);

}  // namespace anyrig
