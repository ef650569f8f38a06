// Internal to the joint describer (skeleton/describer.h): what its three parts share.
//   describer_rules.cc     the word tables: what a joint name says (side, part, limb, level, digit)
//   describer_geometry.cc  limbs, trunk parts and chain levels from the hierarchy, the names and
//                          the rest geometry
//   describer.cc           the sentences (role clauses, words, text) and the public entry points
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "skeleton/describer.h"
#include "skeleton/skeleton.h"

namespace anyrig::describer_internal {

enum class LimbWord { kNone, kArm, kLeg };

// What one joint name says. Every field is a hint; geometry and structure decide the rest.
struct NameInfo {
  std::vector<std::string> tokens;  // lower case
  int side = 0;                     // +1 left, -1 right, 0 silent or contradictory
  std::optional<BodyPart> part;     // axial or special part (tail, ear, wing, spine...)
  LimbWord limb = LimbWord::kNone;  // arm or leg vocabulary
  int front_back = 0;               // +1 front, -1 hind
  std::optional<ChainLevel> level;  // from anatomy words: thigh = proximal, hand = distal...
  bool digit = false;               // finger, thumb, toe
  int digit_index = 0;              // 1 thumb / big toe ... 5 little, 0 unknown
  bool helper = false;              // twist / share helper bone
  bool ground_word = false;         // foot, ankle, target: candidate ground target
  bool head_word = false;           // literally "head" (preferred over "face" for the head)
};

// The name rules (describer_rules.cc).
NameInfo AnalyzeName(const std::string& name);

// What the geometry decides for a rig (describer_geometry.cc): every joint's side, part, pair,
// digit, level and segment (role and text are left to the sentences), and what the role
// clauses depend on besides those.
struct RigStructure {
  std::vector<JointDescription> joints;           // [J]
  std::vector<bool> carries_front, carries_hind;  // [J] front / hind limbs attach here
  bool limbless = false;  // no legs and no arms: the trunk itself moves the body
};

// Inputs as DescribeJoints checked them: positions [J] finite, end sites [E] or empty,
// parents before children.
RigStructure AnalyzeStructure(const Skeleton& skeleton,
                              const std::vector<Eigen::Vector3d>& joint_positions,
                              const std::vector<Eigen::Vector3d>& end_site_positions,
                              const DescriberOptions& options);

}  // namespace anyrig::describer_internal
