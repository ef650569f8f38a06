// The joint describer's sentences and its public entry points (skeleton/describer.h): the role
// clause and the sentence of each joint, the words of the fields, DescribeJoints (the name
// rules and the geometry are in describer_rules.cc and describer_geometry.cc), and the YAML
// overrides.
#include "skeleton/describer.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdlib>

#include "skeleton/describer_internal.h"
#include "skeleton/escape.h"
#include "skeleton/file_io.h"
#include "skeleton/yaml_error.h"

namespace anyrig {
namespace {

// ---------------------------------------------------------------------------------------------
// Roles
// ---------------------------------------------------------------------------------------------

// The function clause of a joint: `limbless`, `carries_front` and `carries_hind` as in
// describer_internal::RigStructure.
std::string Role(const JointDescription& d, bool limbless, bool carries_front, bool carries_hind) {
  const bool leg =
      d.part == BodyPart::kFrontLeg || d.part == BodyPart::kHindLeg || d.part == BodyPart::kLegPair;
  if (d.segment == LimbSegment::kGroundTarget) {
    return "it marks where the limb's end meets the ground";
  }
  if (d.segment == LimbSegment::kHelper) return "it spreads the twist of the limb";
  switch (d.part) {
    case BodyPart::kRoot:
      return "it carries the position and heading of the whole body";
    case BodyPart::kSpine:
      if (limbless) return "it bends in waves to move the body forward";
      if (carries_front) return "it carries the front limbs and turns the chest";
      if (carries_hind) return "it links the hind limbs to the trunk";
      return "it bends and twists the trunk";
    case BodyPart::kNeck:
      return "it raises, lowers and turns the head";
    case BodyPart::kHead:
      return "it aims the face and looks around";
    case BodyPart::kJaw:
      return "it opens and closes the mouth";
    case BodyPart::kTongue:
      return "it reaches out of the mouth";
    case BodyPart::kEye:
      return "it aims the gaze";
    case BodyPart::kEar:
      return "it turns to catch sounds";
    case BodyPart::kTail:
      if (limbless) return "it sweeps side to side to drive the body forward";
      if (d.level == ChainLevel::kBase) return "it lifts and swings the tail";
      return "it swings behind the body to balance it";
    case BodyPart::kArm:
      if (d.segment == LimbSegment::kDigit) {
        return d.digit == 1 ? "it opposes the other digits to grip" : "it curls to grip objects";
      }
      switch (d.level) {
        case ChainLevel::kBase:
          return "it shifts the limb's attachment on the trunk";
        case ChainLevel::kProximal:
          return "it raises and swings the limb";
        case ChainLevel::kMiddle:
          return "it bends the limb to reach";
        case ChainLevel::kDistal:
          return "it reaches and grasps";
        case ChainLevel::kTip:
          return "it grips objects";
      }
      break;
    case BodyPart::kWing:
      return "it flaps to lift the body in flight";
    case BodyPart::kFin:
      return "it steers and stabilizes the body while swimming";
    case BodyPart::kSoftTissue:
      return "it follows the trunk's motion with a delay";
    case BodyPart::kAppendage:
      return "it moves with the body";
    default:
      break;
  }
  if (leg) {
    if (d.segment == LimbSegment::kDigit) return "it spreads to grip the ground";
    switch (d.level) {
      case ChainLevel::kBase:
        return "it links the limb to the trunk and carries the body's weight";
      case ChainLevel::kProximal:
        return "it swings the limb forward and back to step";
      case ChainLevel::kMiddle:
        return "it bends to lift the limb and push off";
      case ChainLevel::kDistal:
        return "it touches the ground during locomotion";
      case ChainLevel::kTip:
        return "it pushes off the ground at each step";
    }
  }
  return "it moves with the body";
}

const char* Ordinal(int n) {
  static const char* kWords[] = {"first", "second", "third",   "fourth",
                                 "fifth", "sixth",  "seventh", "eighth"};
  return n >= 1 && n <= 8 ? kWords[n - 1] : nullptr;
}

std::string LimbNoun(const JointDescription& d) {
  switch (d.part) {
    case BodyPart::kArm:
      return "front limb (arm)";
    case BodyPart::kFrontLeg:
      return "front limb (foreleg)";
    case BodyPart::kHindLeg:
      return "hind limb (leg)";
    case BodyPart::kLegPair: {
      const char* ord = Ordinal(d.pair);
      return ord ? std::string("leg of the ") + ord + " pair"
                 : "leg of pair " + std::to_string(d.pair);
    }
    default:
      return "";
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Words
// ---------------------------------------------------------------------------------------------

const char* JointSideName(JointSide side) {
  switch (side) {
    case JointSide::kLeft:
      return "left";
    case JointSide::kRight:
      return "right";
    case JointSide::kCenter:
      return "center";
  }
  return "center";
}

const char* BodyPartName(BodyPart part) {
  switch (part) {
    case BodyPart::kRoot:
      return "root";
    case BodyPart::kSpine:
      return "spine";
    case BodyPart::kNeck:
      return "neck";
    case BodyPart::kHead:
      return "head";
    case BodyPart::kJaw:
      return "jaw";
    case BodyPart::kTongue:
      return "tongue";
    case BodyPart::kEye:
      return "eye";
    case BodyPart::kEar:
      return "ear";
    case BodyPart::kTail:
      return "tail";
    case BodyPart::kArm:
      return "arm";
    case BodyPart::kFrontLeg:
      return "front leg";
    case BodyPart::kHindLeg:
      return "hind leg";
    case BodyPart::kLegPair:
      return "leg pair";
    case BodyPart::kWing:
      return "wing";
    case BodyPart::kFin:
      return "fin";
    case BodyPart::kSoftTissue:
      return "soft tissue";
    case BodyPart::kAppendage:
      return "appendage";
  }
  return "appendage";
}

const char* ChainLevelName(ChainLevel level) {
  switch (level) {
    case ChainLevel::kBase:
      return "base";
    case ChainLevel::kProximal:
      return "proximal";
    case ChainLevel::kMiddle:
      return "middle";
    case ChainLevel::kDistal:
      return "distal";
    case ChainLevel::kTip:
      return "tip";
  }
  return "middle";
}

const char* LimbSegmentName(LimbSegment segment) {
  switch (segment) {
    case LimbSegment::kMain:
      return "main";
    case LimbSegment::kDigit:
      return "digit";
    case LimbSegment::kHelper:
      return "helper";
    case LimbSegment::kGroundTarget:
      return "ground target";
  }
  return "main";
}

namespace {
template <typename Enum, int N>
std::optional<Enum> ParseByName(const std::string& word, const char* (*name)(Enum)) {
  for (int i = 0; i < N; ++i) {
    if (word == name(static_cast<Enum>(i))) return static_cast<Enum>(i);
  }
  return std::nullopt;
}
}  // namespace

std::optional<JointSide> ParseJointSide(const std::string& w) {
  return ParseByName<JointSide, 3>(w, JointSideName);
}
std::optional<BodyPart> ParseBodyPart(const std::string& w) {
  return ParseByName<BodyPart, static_cast<int>(BodyPart::kAppendage) + 1>(w, BodyPartName);
}
std::optional<ChainLevel> ParseChainLevel(const std::string& w) {
  return ParseByName<ChainLevel, 5>(w, ChainLevelName);
}
std::optional<LimbSegment> ParseLimbSegment(const std::string& w) {
  return ParseByName<LimbSegment, 4>(w, LimbSegmentName);
}

std::string ComposeDescriptionText(const JointDescription& d) {
  const std::string side = JointSideName(d.side);
  const std::string where =
      d.side == JointSide::kCenter ? "on the body's center line" : "on the " + side + " side";
  const std::string level = ChainLevelName(d.level);
  const std::string limb = LimbNoun(d);
  std::string subject;
  if (!limb.empty()) {
    const std::string owner = (d.side == JointSide::kCenter ? "center " : side + " ") + limb;
    switch (d.segment) {
      case LimbSegment::kMain:
        subject = level + " segment of the " + owner;
        break;
      case LimbSegment::kDigit:
        if (d.digit >= 1 && d.digit <= 5) {
          const char* at = d.level == ChainLevel::kBase
                               ? "base"
                               : (d.level == ChainLevel::kTip ? "tip" : "middle");
          subject = std::string(at) + " of the " + Ordinal(d.digit) + " digit of the " + owner;
        } else {
          subject = "digit at the end of the " + owner;
        }
        break;
      case LimbSegment::kHelper:
        subject = "twist helper in the " + level + " segment of the " + owner;
        break;
      case LimbSegment::kGroundTarget:
        subject = "ground contact target of the " + owner;
        break;
    }
    return subject + ", " + d.role;
  }
  const std::string owner_side = d.side == JointSide::kCenter ? "" : side + " ";
  auto run = [&](const std::string& bare_noun) {
    const std::string noun = owner_side + bare_noun;
    switch (d.level) {
      case ChainLevel::kBase:
        return "base of the " + noun;
      case ChainLevel::kTip:
        return "tip of the " + noun;
      default:
        return level + " segment of the " + noun;
    }
  };
  switch (d.part) {
    case BodyPart::kRoot:
      subject = "root of the skeleton";
      break;
    case BodyPart::kSpine: {
      static const char* kSpine[] = {"base of the spine", "lower segment of the spine",
                                     "middle segment of the spine", "upper segment of the spine",
                                     "top of the spine"};
      subject = kSpine[static_cast<int>(d.level)];
      break;
    }
    case BodyPart::kNeck: {
      static const char* kNeck[] = {"base of the neck", "lower segment of the neck",
                                    "middle segment of the neck", "upper segment of the neck",
                                    "top of the neck"};
      subject = kNeck[static_cast<int>(d.level)];
      break;
    }
    case BodyPart::kHead:
      subject = "head";
      break;
    case BodyPart::kJaw:
      subject = run("jaw");
      break;
    case BodyPart::kTongue:
      subject = run("tongue");
      break;
    case BodyPart::kEye:
      subject = owner_side + "eye";
      break;
    case BodyPart::kEar:
      subject = run("ear");
      break;
    case BodyPart::kTail:
      subject = run("tail");
      break;
    case BodyPart::kWing:
      subject = run("wing");
      break;
    case BodyPart::kFin:
      subject = run("fin");
      break;
    case BodyPart::kSoftTissue:
      subject = owner_side + "soft-tissue joint of the trunk";
      break;
    default:
      subject = d.segment == LimbSegment::kGroundTarget ? owner_side + "ground contact target"
                                                        : run("appendage");
      break;
  }
  if (d.side != JointSide::kCenter) {
    switch (d.part) {
      case BodyPart::kRoot:
      case BodyPart::kSpine:
      case BodyPart::kNeck:
      case BodyPart::kHead:
        return subject + ", " + where + ", " + d.role;
      default:
        return subject + ", " + d.role;  // "tip of the left ear": the side is in the noun
    }
  }
  return subject + ", " + where + ", " + d.role;
}
Result<std::vector<JointDescription>> DescribeJoints(
    const Skeleton& skeleton, const std::vector<Eigen::Vector3d>& joint_positions,
    const std::vector<Eigen::Vector3d>& end_site_positions, const DescriberOptions& options) {
  const int joints = skeleton.num_joints();
  if (static_cast<int>(joint_positions.size()) != joints) {
    return Status::Error("DescribeJoints: " + std::to_string(joints) + " joints but " +
                         std::to_string(joint_positions.size()) + " rest positions");
  }
  if (!end_site_positions.empty() && end_site_positions.size() != skeleton.end_sites.size()) {
    return Status::Error("DescribeJoints: " + std::to_string(skeleton.end_sites.size()) +
                         " End Sites but " + std::to_string(end_site_positions.size()) +
                         " End Site positions");
  }
  if (static_cast<int>(skeleton.parents.size()) != joints || joints == 0) {
    return Status::Error("DescribeJoints: skeleton has no joints or a parent list of another size");
  }
  for (int j = 1; j < joints; ++j) {
    if (skeleton.parents[j] < 0 || skeleton.parents[j] >= j) {
      return Status::Error("DescribeJoints: joint '" + skeleton.names[j] +
                           "' has a parent that does not come before it");
    }
  }
  for (int j = 0; j < joints; ++j) {
    if (!joint_positions[j].allFinite()) {
      return Status::Error("DescribeJoints: rest position of joint '" + skeleton.names[j] +
                           "' is not finite");
    }
  }
  for (const Eigen::Vector3d& p : end_site_positions) {
    if (!p.allFinite()) return Status::Error("DescribeJoints: an End Site position is not finite");
  }
  describer_internal::RigStructure rig = describer_internal::AnalyzeStructure(
      skeleton, joint_positions, end_site_positions, options);
  for (int j = 0; j < joints; ++j) {
    JointDescription& d = rig.joints[j];
    d.role = Role(d, rig.limbless, rig.carries_front[j], rig.carries_hind[j]);
    d.text = ComposeDescriptionText(d);
  }
  return rig.joints;
}

// ---------------------------------------------------------------------------------------------
// YAML overrides
// ---------------------------------------------------------------------------------------------

namespace {

std::string At(const std::string& source, const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  return mark.line >= 0 ? source + ":" + std::to_string(mark.line + 1) : source;
}

Result<JointDescriptionOverride> ParseJointOverride(const YAML::Node& node,
                                                    const std::string& source,
                                                    const std::string& path) {
  JointDescriptionOverride o;
  if (node.IsScalar()) {
    o.text = node.as<std::string>();
    return o;
  }
  if (!node.IsMap()) {
    return Status::Error(At(source, node) + ": " + path +
                         ": expected a sentence or a map of fields");
  }
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    const YAML::Node& value = kv.second;
    const std::string where = At(source, kv.first) + ": " + path + "." + key;
    if (!value.IsScalar()) return Status::Error(where + ": expected a single value");
    const std::string v = value.as<std::string>();
    auto bad = [&](const std::string& expected) {
      return Status::Error(where + ": '" + EscapeForMessage(v) + "' is not " + expected);
    };
    if (key == "text") {
      o.text = v;
    } else if (key == "role") {
      o.role = v;
    } else if (key == "side") {
      if (!(o.side = ParseJointSide(v))) return bad("left, right or center");
    } else if (key == "part") {
      if (!(o.part = ParseBodyPart(v))) return bad("a body part (e.g. arm, hind leg, tail)");
    } else if (key == "level") {
      if (!(o.level = ParseChainLevel(v))) return bad("base, proximal, middle, distal or tip");
    } else if (key == "segment") {
      if (!(o.segment = ParseLimbSegment(v))) return bad("main, digit, helper or ground target");
    } else if (key == "pair" || key == "digit") {
      char* end = nullptr;
      const long n = std::strtol(v.c_str(), &end, 10);
      const long most = key == "pair" ? 1000 : 5;
      if (v.empty() || *end != '\0' || n < 0 || n > most) {
        return bad(key == "pair" ? "a pair number" : "a digit number from 0 to 5");
      }
      (key == "pair" ? o.pair : o.digit) = static_cast<int>(n);
    } else {
      return Status::Error(At(source, kv.first) + ": unknown key '" + EscapeForMessage(path + "." + key, 120) +
                           "' (expected text, side, part, pair, level, segment, digit, role)");
    }
  }
  return o;
}

}  // namespace

Result<DescriptionOverrides> ReadDescriptionOverridesString(const std::string& yaml,
                                                            const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    return Status::Error(source + ":" + std::to_string(e.mark.line + 1) + ": " + YamlErrorText(e));
  }
  DescriptionOverrides out;
  out.source = source;
  if (root.IsNull()) return out;
  if (!root.IsMap()) return Status::Error(At(source, root) + ": expected a map with 'joints'");
  try {
    for (const auto& kv : root) {
      const std::string key = kv.first.as<std::string>();
      if (key == "format") {
        const std::string v = kv.second.as<std::string>();
        if (v != "anyrig-joint-descriptions/1") {
          return Status::Error(At(source, kv.second) + ": format: '" + EscapeForMessage(v) +
                               "' is not anyrig-joint-descriptions/1");
        }
      } else if (key == "rig") {
        // Informative only.
      } else if (key == "joints") {
        if (kv.second.IsNull()) continue;
        if (!kv.second.IsMap()) {
          return Status::Error(At(source, kv.second) + ": joints: expected a map by joint name");
        }
        for (const auto& joint : kv.second) {
          const std::string name = joint.first.as<std::string>();
          if (out.joints.count(name)) {
            return Status::Error(At(source, joint.first) + ": joints." + name + " given twice");
          }
          auto o = ParseJointOverride(joint.second, source, "joints." + name);
          if (!o.ok()) return o.status();
          out.joints[name] = *o;
        }
      } else {
        return Status::Error(At(source, kv.first) + ": unknown key '" + EscapeForMessage(key) +
                             "' (expected format, rig, joints)");
      }
    }
  } catch (const YAML::Exception& e) {
    return Status::Error(source + ":" + std::to_string(e.mark.line + 1) + ": " + YamlErrorText(e));
  }
  return out;
}

Result<DescriptionOverrides> ReadDescriptionOverridesFile(const std::string& path) {
  Result<std::string> text = ReadWholeFile(path);
  if (!text.ok()) return text.status();
  return ReadDescriptionOverridesString(*text, path);
}

Status ApplyDescriptionOverrides(const DescriptionOverrides& overrides, const Skeleton& skeleton,
                                 std::vector<JointDescription>* descriptions) {
  if (static_cast<int>(descriptions->size()) != skeleton.num_joints()) {
    return Status::Error(overrides.source + ": descriptions and skeleton differ in size");
  }
  for (const auto& [name, o] : overrides.joints) {
    if (skeleton.Find(name) < 0) {
      return Status::Error(overrides.source + ": joints." + name +
                           ": the skeleton has no joint of that name");
    }
  }
  for (const auto& [name, o] : overrides.joints) {
    JointDescription& d = (*descriptions)[skeleton.Find(name)];
    if (o.side) d.side = *o.side;
    if (o.part) d.part = *o.part;
    if (o.pair) d.pair = *o.pair;
    if (o.digit) d.digit = *o.digit;
    if (o.level) d.level = *o.level;
    if (o.segment) d.segment = *o.segment;
    if (o.role) d.role = *o.role;
    d.text = o.text ? *o.text : ComposeDescriptionText(d);
  }
  return Status::Ok();
}

std::string WriteDescriptionsYaml(const Skeleton& skeleton,
                                  const std::vector<JointDescription>& descriptions,
                                  const std::string& rig) {
  YAML::Emitter out;
  out << YAML::Comment(
             "anyrig joint descriptions: edit `text` to change a sentence, or delete `text`\n"
             "and edit the fields to have it recomposed; joints left out keep the describer's.")
      << YAML::Newline;
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "anyrig-joint-descriptions/1";
  if (!rig.empty()) out << YAML::Key << "rig" << YAML::Value << rig;
  out << YAML::Key << "joints" << YAML::Value << YAML::BeginMap;
  const size_t n = std::min(descriptions.size(), skeleton.names.size());
  for (size_t j = 0; j < n; ++j) {
    const JointDescription& d = descriptions[j];
    out << YAML::Key << skeleton.names[j] << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "side" << YAML::Value << JointSideName(d.side);
    out << YAML::Key << "part" << YAML::Value << BodyPartName(d.part);
    if (d.part == BodyPart::kLegPair) out << YAML::Key << "pair" << YAML::Value << d.pair;
    out << YAML::Key << "level" << YAML::Value << ChainLevelName(d.level);
    out << YAML::Key << "segment" << YAML::Value << LimbSegmentName(d.segment);
    if (d.segment == LimbSegment::kDigit) out << YAML::Key << "digit" << YAML::Value << d.digit;
    out << YAML::Key << "role" << YAML::Value << YAML::DoubleQuoted << d.role;
    out << YAML::Key << "text" << YAML::Value << YAML::DoubleQuoted << d.text;
    out << YAML::EndMap;
  }
  out << YAML::EndMap << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

Status WriteDescriptionsYamlFile(const std::string& path, const Skeleton& skeleton,
                                 const std::vector<JointDescription>& descriptions,
                                 const std::string& rig) {
  return WriteFileAtomically(path, WriteDescriptionsYaml(skeleton, descriptions, rig));
}

}  // namespace anyrig
