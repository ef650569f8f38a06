// Joint describer: one neutral, functional English sentence per joint ("distal segment of the
// left front limb (foreleg), it touches the ground during locomotion"), made from joint names
// and canonical rest geometry. The sentences stand in for SATA's MLLM labels: a sentence
// encoder turns them into the static feature X_t, so functionally matching joints of different
// species must read alike, and the side must never be wrong. The text names functions, never
// species. Each rig may override any joint through a YAML file in the format that
// WriteDescriptionsYaml produces.
#pragma once

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig {

enum class JointSide { kCenter, kLeft, kRight };

// What the joint belongs to. Front limbs are one family whether they reach the ground or not
// (an arm and a foreleg share the words "front limb"); likewise hind limbs.
enum class BodyPart {
  kRoot,   // joint 0: carries the whole body's position and heading
  kSpine,  // pelvis, back, chest, body segments of limbless or swimming bodies
  kNeck,
  kHead,
  kJaw,  // jaw, mouth, teeth
  kTongue,
  kEye,
  kEar,
  kTail,      // tail, stinger, rear body segments behind the hind limbs
  kArm,       // front limb that does not carry the body (upright bodies, small forelimbs)
  kFrontLeg,  // front limb that carries the body
  kHindLeg,   // hind limb (the legs of an upright body too)
  kLegPair,   // legs of a body with three or more pairs, numbered front to back
  kWing,
  kFin,         // fin or flipper
  kSoftTissue,  // breast, belly and other secondary-motion joints
  kAppendage,   // anything the rules cannot place further
};

// Level along the joint's chain, from where the chain leaves the body to its free end.
enum class ChainLevel { kBase, kProximal, kMiddle, kDistal, kTip };

// Where inside its limb the joint sits.
enum class LimbSegment {
  kMain,          // on the limb's main chain
  kDigit,         // a finger, toe or thumb chain beyond the distal segment
  kHelper,        // twist or share helper bone that follows the main chain
  kGroundTarget,  // a single bone the animation plants on the ground for the limb (IK target)
};

struct JointDescription {
  JointSide side = JointSide::kCenter;
  BodyPart part = BodyPart::kAppendage;
  int pair = 0;  // kLegPair only: 1 = frontmost pair
  // kDigit only: 1 = thumb or big toe, 2 = index, 3 = middle, 4 = ring, 5 = little; 0 unknown.
  int digit = 0;
  ChainLevel level = ChainLevel::kMiddle;
  LimbSegment segment = LimbSegment::kMain;
  std::string role;  // the function clause, e.g. "it touches the ground during locomotion"
  std::string text;  // the sentence given to the sentence encoder
  // The joint's name says one side but its limb (the other names in it and the geometry) says
  // the other; the limb wins. Real case: the Quaternius knight's left thumb is named Thumb_R.
  bool name_conflicts_with_side = false;
};

struct DescriberOptions {
  // A joint is off the center line when |x - x_root| exceeds this fraction of the rig's size
  // (largest extent of its bounding box: the length of a long body, the height of an upright).
  double side_tolerance = 0.02;
  // A limb reaches the ground when its lowest point is within this fraction of the rig height
  // of the rig's lowest point.
  double ground_tolerance = 0.1;
  // Two unnamed limbs mirror each other when their joint positions, x mirrored, agree within
  // this fraction of the rig's size (mean distance). Unnamed one-sided chains without a mirror
  // partner (a swinging tail) are not limbs.
  double mirror_tolerance = 0.15;
};

// Describes every joint. `joint_positions` [J] and `end_site_positions` [E] (same order as
// skeleton.end_sites; may be empty) are rest positions in CANONICAL axes: Y up, facing +Z,
// left = +X. Pure and deterministic. Errors only on mismatched sizes.
Result<std::vector<JointDescription>> DescribeJoints(
    const Skeleton& skeleton, const std::vector<Eigen::Vector3d>& joint_positions,
    const std::vector<Eigen::Vector3d>& end_site_positions = {},
    const DescriberOptions& options = {});

// The sentence for the fields side, part, pair, level, segment and role of `description`.
std::string ComposeDescriptionText(const JointDescription& description);

// Words used in the text and in the YAML files: "left", "front leg", "distal", "digit"...
const char* JointSideName(JointSide side);
const char* BodyPartName(BodyPart part);
const char* ChainLevelName(ChainLevel level);
const char* LimbSegmentName(LimbSegment segment);
std::optional<JointSide> ParseJointSide(const std::string& word);
std::optional<BodyPart> ParseBodyPart(const std::string& word);
std::optional<ChainLevel> ParseChainLevel(const std::string& word);
std::optional<LimbSegment> ParseLimbSegment(const std::string& word);

// Per-joint override from a rig's YAML file. Unset fields keep the describer's value; when
// `text` is unset and any field is set, the text is recomposed from the fields.
struct JointDescriptionOverride {
  std::optional<std::string> text;
  std::optional<JointSide> side;
  std::optional<BodyPart> part;
  std::optional<int> pair;
  std::optional<int> digit;
  std::optional<ChainLevel> level;
  std::optional<LimbSegment> segment;
  std::optional<std::string> role;
};

struct DescriptionOverrides {
  std::string source;                                      // file name, used in error messages
  std::map<std::string, JointDescriptionOverride> joints;  // by joint name
};

// YAML format (what WriteDescriptionsYaml writes):
//   format: anyrig-joint-descriptions/1     # optional
//   rig: fox                                # optional, informative
//   joints:
//     Hand_L: "distal segment of the left front limb (arm), it reaches and grasps"
//     Tail3: {side: center, part: tail, level: tip, role: "it balances the body", text: "..."}
// Fields: text, side, part, pair (leg pairs), level, segment, digit (digits), role.
// Unknown keys, bad values and malformed YAML are errors naming the file, line and key path.
Result<DescriptionOverrides> ReadDescriptionOverridesFile(const std::string& path);
Result<DescriptionOverrides> ReadDescriptionOverridesString(const std::string& yaml,
                                                            const std::string& source);

// Applies `overrides` to `descriptions` [J] of `skeleton`. A joint name the skeleton lacks is
// an error naming the file and the joint; nothing is changed then.
Status ApplyDescriptionOverrides(const DescriptionOverrides& overrides, const Skeleton& skeleton,
                                 std::vector<JointDescription>* descriptions);

// YAML a user can edit and hand back to ReadDescriptionOverrides*: every joint with all its
// fields and its text. `rig` is written as the informative `rig:` key (omitted when empty).
std::string WriteDescriptionsYaml(const Skeleton& skeleton,
                                  const std::vector<JointDescription>& descriptions,
                                  const std::string& rig = "");
// Writes a temporary file next to `path` and renames it.
Status WriteDescriptionsYamlFile(const std::string& path, const Skeleton& skeleton,
                                 const std::vector<JointDescription>& descriptions,
                                 const std::string& rig = "");

}  // namespace anyrig
