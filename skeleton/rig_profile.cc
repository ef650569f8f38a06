#include "skeleton/rig_profile.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "skeleton/escape.h"
#include "skeleton/file_io.h"
#include "skeleton/kinematics.h"
#include "skeleton/yaml_error.h"

namespace anyrig {

bool RigMatchRule::Matches(const Skeleton& skeleton) const {
  if (!root.empty() && (skeleton.num_joints() == 0 || skeleton.names[0] != root)) return false;
  if (num_joints > 0 && skeleton.num_joints() != num_joints) return false;
  for (const std::string& name : joint_names) {
    if (skeleton.Find(name) < 0) return false;
  }
  if (rest_extent) {
    const Eigen::Vector3d extent = RestExtent(skeleton);
    for (int a = 0; a < 3; ++a) {
      const double want = (*rest_extent)[a];
      if (std::abs(extent[a] - want) >
          extent_tolerance * std::max(rest_extent->maxCoeff(), 1e-12)) {
        return false;
      }
    }
  }
  return true;
}

int RigMatchRule::Specificity() const {
  return (root.empty() ? 0 : 1) + (num_joints > 0 ? 1 : 0) + static_cast<int>(joint_names.size()) +
         (rest_extent ? 3 : 0);
}

const char* ReferencePoseKindName(ReferencePoseKind kind) {
  switch (kind) {
    case ReferencePoseKind::kAuto:
      return "auto";
    case ReferencePoseKind::kRest:
      return "rest";
    case ReferencePoseKind::kFrame:
      return "frame";
    case ReferencePoseKind::kPinned:
      return "pinned";
    case ReferencePoseKind::kStanding:
      return "standing";
  }
  return "?";
}

bool RigProfile::Matches(const Skeleton& skeleton) const {
  for (const RigMatchRule& rule : match) {
    if (rule.Matches(skeleton)) return true;
  }
  return false;
}

RigProfile DefaultRigProfile() { return RigProfile(); }

RigProfile StandingIntake(const RigProfile& profile) {
  RigProfile out = profile;
  out.forward.reset();
  out.height.reset();
  out.reference_pose = ReferencePoseSpec();
  out.reference_pose.kind = ReferencePoseKind::kStanding;
  return out;
}

Eigen::Vector3d RestExtent(const Skeleton& skeleton) {
  const WorldMotion rest = RestPoseWorld(skeleton);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& p : rest.positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  for (const auto& p : rest.end_sites) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return skeleton.num_joints() == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(hi - lo);
}

namespace {

// Parsing context: the file name and the dotted path of the node being read.
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  Status Error(const std::string& path, const YAML::Node& node, const std::string& what) const {
    std::string where = file_;
    const YAML::Mark mark = node.Mark();
    if (mark.line >= 0) where += ":" + std::to_string(mark.line + 1);
    return Status::Error(where + ": key '" + EscapeForMessage(path, 120) + "': " + what);
  }

  // Every key of `map` must be in `allowed`.
  Status CheckKeys(const std::string& path, const YAML::Node& map,
                   const std::set<std::string>& allowed) const {
    if (!map.IsMap()) return Error(path.empty() ? "(top)" : path, map, "expected a mapping");
    for (const auto& kv : map) {
      const std::string key = kv.first.as<std::string>();
      if (!allowed.count(key)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        return Error(Join(path, key), kv.first, "unknown key (expected one of: " + list + ")");
      }
    }
    return Status::Ok();
  }

  static std::string Join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  Status String(const std::string& path, const YAML::Node& node, std::string* out) const {
    if (!node.IsScalar()) return Error(path, node, "expected a string");
    *out = node.as<std::string>();
    return Status::Ok();
  }

  Status Double(const std::string& path, const YAML::Node& node, double* out) const {
    if (!node.IsScalar()) return Error(path, node, "expected a number");
    try {
      *out = node.as<double>();
    } catch (const YAML::Exception&) {
      return Error(path, node, "expected a number, got '" + EscapeForMessage(node.as<std::string>()) + "'");
    }
    if (!std::isfinite(*out)) return Error(path, node, "expected a finite number");
    return Status::Ok();
  }

  Status Int(const std::string& path, const YAML::Node& node, int* out) const {
    if (!node.IsScalar()) return Error(path, node, "expected an integer");
    try {
      *out = node.as<int>();
    } catch (const YAML::Exception&) {
      return Error(path, node, "expected an integer, got '" + EscapeForMessage(node.as<std::string>()) + "'");
    }
    return Status::Ok();
  }

  Status Vector(const std::string& path, const YAML::Node& node, Eigen::Vector3d* out) const {
    if (!node.IsSequence() || node.size() != 3) return Error(path, node, "expected [x, y, z]");
    for (int a = 0; a < 3; ++a) {
      Status s = Double(path + "[" + std::to_string(a) + "]", node[a], &(*out)[a]);
      if (!s.ok()) return s;
    }
    return Status::Ok();
  }

  // "+X", "-z", "Y" or [x, y, z]; normalised.
  Status Axis(const std::string& path, const YAML::Node& node, Eigen::Vector3d* out) const {
    if (node.IsScalar()) {
      std::string text = node.as<std::string>();
      double sign = 1.0;
      if (!text.empty() && (text[0] == '+' || text[0] == '-')) {
        sign = text[0] == '-' ? -1.0 : 1.0;
        text = text.substr(1);
      }
      if (text.size() == 1) {
        const char c = static_cast<char>(std::toupper(static_cast<unsigned char>(text[0])));
        if (c >= 'X' && c <= 'Z') {
          *out = sign * Eigen::Vector3d::Unit(c - 'X');
          return Status::Ok();
        }
      }
      return Error(path, node, "expected an axis like +Y or -Z, or [x, y, z]");
    }
    Status s = Vector(path, node, out);
    if (!s.ok()) return s;
    if (out->norm() < 1e-9) return Error(path, node, "axis has zero length");
    out->normalize();
    return Status::Ok();
  }

  Status NameList(const std::string& path, const YAML::Node& node,
                  std::vector<std::string>* out) const {
    if (!node.IsSequence()) return Error(path, node, "expected a list of joint names");
    for (size_t i = 0; i < node.size(); ++i) {
      std::string name;
      Status s = String(path + "[" + std::to_string(i) + "]", node[i], &name);
      if (!s.ok()) return s;
      out->push_back(name);
    }
    return Status::Ok();
  }

  Status VectorMap(const std::string& path, const YAML::Node& node,
                   std::map<std::string, Eigen::Vector3d>* out) const {
    if (!node.IsMap()) return Error(path, node, "expected a mapping of joint name to [x, y, z]");
    for (const auto& kv : node) {
      const std::string key = kv.first.as<std::string>();
      Eigen::Vector3d v;
      Status s = Vector(Join(path, key), kv.second, &v);
      if (!s.ok()) return s;
      if (!out->emplace(key, v).second) return Error(Join(path, key), kv.first, "listed twice");
    }
    return Status::Ok();
  }

  Status Rule(const std::string& path, const YAML::Node& node, RigMatchRule* rule) const {
    Status s =
        CheckKeys(path, node, {"root", "joints", "names", "rest_extent", "extent_tolerance"});
    if (!s.ok()) return s;
    if (node["root"]) s = String(Join(path, "root"), node["root"], &rule->root);
    if (s.ok() && node["joints"]) s = Int(Join(path, "joints"), node["joints"], &rule->num_joints);
    if (s.ok() && node["names"])
      s = NameList(Join(path, "names"), node["names"], &rule->joint_names);
    if (s.ok() && node["rest_extent"]) {
      Eigen::Vector3d extent;
      s = Vector(Join(path, "rest_extent"), node["rest_extent"], &extent);
      rule->rest_extent = extent;
    }
    if (s.ok() && node["extent_tolerance"]) {
      s = Double(Join(path, "extent_tolerance"), node["extent_tolerance"], &rule->extent_tolerance);
    }
    return s;
  }

  Status Reference(const std::string& path, const YAML::Node& node, ReferencePoseSpec* spec) const {
    Status s = CheckKeys(path, node,
                         {"from", "frame", "note", "euler_order", "rotations", "translations"});
    if (!s.ok()) return s;
    if (node["from"]) {
      std::string kind;
      s = String(Join(path, "from"), node["from"], &kind);
      if (!s.ok()) return s;
      if (kind == "auto") {
        spec->kind = ReferencePoseKind::kAuto;
      } else if (kind == "rest") {
        spec->kind = ReferencePoseKind::kRest;
      } else if (kind == "frame") {
        spec->kind = ReferencePoseKind::kFrame;
      } else if (kind == "pinned") {
        spec->kind = ReferencePoseKind::kPinned;
      } else if (kind == "standing") {
        spec->kind = ReferencePoseKind::kStanding;
      } else {
        return Error(Join(path, "from"), node["from"],
                     "expected auto, rest, frame, pinned or standing, got '" +
                         EscapeForMessage(kind) + "'");
      }
    } else if (node["rotations"]) {
      spec->kind = ReferencePoseKind::kPinned;
    }
    if (node["frame"]) {
      s = Int(Join(path, "frame"), node["frame"], &spec->frame);
      if (s.ok() && spec->frame < 0) s = Error(Join(path, "frame"), node["frame"], "must be >= 0");
      if (!s.ok()) return s;
    }
    if (node["note"]) {
      s = String(Join(path, "note"), node["note"], &spec->note);
      if (!s.ok()) return s;
    }
    if (node["euler_order"]) {
      std::string text;
      s = String(Join(path, "euler_order"), node["euler_order"], &text);
      if (!s.ok()) return s;
      Result<EulerOrder> order = ParseEulerOrder(text);
      if (!order.ok())
        return Error(Join(path, "euler_order"), node["euler_order"], order.status().message());
      spec->euler_order = *order;
    }
    if (node["rotations"]) {
      s = VectorMap(Join(path, "rotations"), node["rotations"], &spec->rotations_deg);
      if (!s.ok()) return s;
    }
    if (node["translations"]) {
      s = VectorMap(Join(path, "translations"), node["translations"], &spec->translations);
      if (!s.ok()) return s;
    }
    if (spec->kind == ReferencePoseKind::kPinned && spec->rotations_deg.empty()) {
      return Error(Join(path, "rotations"), node, "a pinned reference pose needs rotations");
    }
    return Status::Ok();
  }

  Status Profile(const YAML::Node& root, RigProfile* profile) const {
    Status s = CheckKeys("", root,
                         {"name", "match", "cm_per_unit", "height", "up", "forward", "motion_root",
                          "reference_pose"});
    if (!s.ok()) return s;
    if (!root["name"]) return Error("name", root, "missing (every profile has a name)");
    s = String("name", root["name"], &profile->name);
    if (!s.ok()) return s;
    if (const YAML::Node match = root["match"]) {
      if (match.IsSequence()) {
        for (size_t i = 0; i < match.size(); ++i) {
          RigMatchRule rule;
          s = Rule("match[" + std::to_string(i) + "]", match[i], &rule);
          if (!s.ok()) return s;
          profile->match.push_back(rule);
        }
      } else {
        RigMatchRule rule;
        s = Rule("match", match, &rule);
        if (!s.ok()) return s;
        profile->match.push_back(rule);
      }
    }
    if (root["cm_per_unit"]) {
      double cm = 0;
      s = Double("cm_per_unit", root["cm_per_unit"], &cm);
      if (s.ok() && cm <= 0) s = Error("cm_per_unit", root["cm_per_unit"], "must be > 0");
      if (!s.ok()) return s;
      profile->cm_per_unit = cm;
    }
    if (root["height"]) {
      double height = 0;
      s = Double("height", root["height"], &height);
      if (s.ok() && height <= 0) s = Error("height", root["height"], "must be > 0");
      if (!s.ok()) return s;
      profile->height = height;
    }
    Eigen::Vector3d axis;
    if (root["up"]) {
      s = Axis("up", root["up"], &axis);
      if (!s.ok()) return s;
      profile->up = axis;
    }
    if (root["forward"]) {
      s = Axis("forward", root["forward"], &axis);
      if (!s.ok()) return s;
      profile->forward = axis;
    }
    if (profile->up && profile->forward && std::abs(profile->up->dot(*profile->forward)) > 0.99) {
      return Error("forward", root["forward"], "is parallel to up");
    }
    if (root["motion_root"]) {
      s = String("motion_root", root["motion_root"], &profile->motion_root);
      if (!s.ok()) return s;
    }
    if (root["reference_pose"]) {
      s = Reference("reference_pose", root["reference_pose"], &profile->reference_pose);
      if (!s.ok()) return s;
    }
    return Status::Ok();
  }

 private:
  std::string file_;
};

std::string FormatNumber(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.12g", v);
  return buffer;
}

std::string FormatVector(const Eigen::Vector3d& v) {
  return "[" + FormatNumber(v.x()) + ", " + FormatNumber(v.y()) + ", " + FormatNumber(v.z()) + "]";
}

std::string FormatAxis(const Eigen::Vector3d& v) {
  for (int a = 0; a < 3; ++a) {
    for (double sign : {1.0, -1.0}) {
      if ((v - sign * Eigen::Vector3d::Unit(a)).norm() < 1e-12) {
        return std::string(sign > 0 ? "+" : "-") + static_cast<char>('X' + a);
      }
    }
  }
  return FormatVector(v);
}

// Joint names are plain BVH tokens, but quote them so YAML never reads one as a number/bool.
std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace

Result<RigProfile> ParseRigProfile(const std::string& yaml_text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    return Status::Error(name + ":" + std::to_string(e.mark.line + 1) + ": " + YamlErrorText(e));
  }
  RigProfile profile;
  profile.file = name;
  Reader reader(name);
  try {
    Status s = reader.Profile(root, &profile);
    if (!s.ok()) return s;
  } catch (const YAML::Exception& e) {
    return Status::Error(name + ":" + std::to_string(e.mark.line + 1) + ": " + YamlErrorText(e));
  }
  return profile;
}

Result<RigProfile> LoadRigProfile(const std::string& path) {
  Result<std::string> text = ReadWholeFile(path);
  if (!text.ok()) return text.status();
  return ParseRigProfile(*text, path);
}

Result<std::vector<RigProfile>> LoadRigProfiles(const std::string& folder) {
  namespace fs = std::filesystem;
  std::error_code error;
  if (!fs::is_directory(folder, error)) return Status::Error(folder + ": not a folder");
  std::vector<std::string> paths;
  for (const auto& entry : fs::directory_iterator(folder, error)) {
    const std::string ext = entry.path().extension().string();
    if (entry.is_regular_file() && (ext == ".yaml" || ext == ".yml")) {
      paths.push_back(entry.path().string());
    }
  }
  if (error) return Status::Error(folder + ": " + error.message());
  std::sort(paths.begin(), paths.end());
  std::vector<RigProfile> profiles;
  std::map<std::string, std::string> seen;
  for (const std::string& path : paths) {
    Result<RigProfile> profile = LoadRigProfile(path);
    if (!profile.ok()) return profile.status();
    auto [it, inserted] = seen.emplace(profile->name, path);
    if (!inserted) {
      return Status::Error(path + ": key 'name': '" + profile->name + "' is also the name in " +
                           it->second);
    }
    profiles.push_back(std::move(profile).value());
  }
  return profiles;
}

std::string RigProfileToYaml(const RigProfile& profile) {
  std::ostringstream out;
  out << "name: " << Quote(profile.name) << "\n";
  if (!profile.match.empty()) {
    out << "match:\n";
    for (const RigMatchRule& rule : profile.match) {
      bool first = true;  // the first key of a rule carries the list dash
      auto key = [&](const char* k) -> std::ostream& {
        out << (first ? "  - " : "    ") << k << ": ";
        first = false;
        return out;
      };
      if (!rule.root.empty()) key("root") << Quote(rule.root) << "\n";
      if (rule.num_joints > 0) key("joints") << rule.num_joints << "\n";
      if (!rule.joint_names.empty()) {
        std::string list;
        for (const auto& n : rule.joint_names) list += (list.empty() ? "" : ", ") + Quote(n);
        key("names") << "[" << list << "]\n";
      }
      if (rule.rest_extent) {
        key("rest_extent") << FormatVector(*rule.rest_extent) << "\n";
        key("extent_tolerance") << FormatNumber(rule.extent_tolerance) << "\n";
      }
      if (first) out << "  - {}\n";
    }
  }
  if (profile.cm_per_unit) out << "cm_per_unit: " << FormatNumber(*profile.cm_per_unit) << "\n";
  if (profile.height) out << "height: " << FormatNumber(*profile.height) << "\n";
  if (profile.up) out << "up: " << FormatAxis(*profile.up) << "\n";
  if (profile.forward) out << "forward: " << FormatAxis(*profile.forward) << "\n";
  if (!profile.motion_root.empty()) out << "motion_root: " << Quote(profile.motion_root) << "\n";
  const ReferencePoseSpec& ref = profile.reference_pose;
  out << "reference_pose:\n";
  out << "  from: " << ReferencePoseKindName(ref.kind) << "\n";
  if (ref.kind == ReferencePoseKind::kFrame) out << "  frame: " << ref.frame << "\n";
  if (!ref.note.empty()) out << "  note: " << Quote(ref.note) << "\n";
  if (ref.kind == ReferencePoseKind::kPinned) {
    out << "  euler_order: " << EulerOrderName(ref.euler_order) << "\n";
    out << "  rotations:\n";
    for (const auto& [joint, angles] : ref.rotations_deg) {
      out << "    " << Quote(joint) << ": " << FormatVector(angles) << "\n";
    }
    if (!ref.translations.empty()) {
      out << "  translations:\n";
      for (const auto& [joint, t] : ref.translations) {
        out << "    " << Quote(joint) << ": " << FormatVector(t) << "\n";
      }
    }
  }
  return out.str();
}

const RigProfile* FindRigProfile(const std::vector<RigProfile>& profiles,
                                 const Skeleton& skeleton) {
  const RigProfile* best = nullptr;
  int best_score = -1;
  for (const RigProfile& profile : profiles) {
    for (const RigMatchRule& rule : profile.match) {
      if (rule.Specificity() > best_score && rule.Matches(skeleton)) {
        best = &profile;
        best_score = rule.Specificity();
      }
    }
  }
  return best;
}

const RigProfile* FindRigProfileByName(const std::vector<RigProfile>& profiles,
                                       const std::string& name) {
  for (const RigProfile& profile : profiles) {
    if (profile.name == name) return &profile;
  }
  return nullptr;
}

Result<Pose> ResolvePinnedOrFramePose(const ReferencePoseSpec& spec, const Skeleton& skeleton,
                                      const Motion& motion, std::vector<std::string>* warnings) {
  switch (spec.kind) {
    case ReferencePoseKind::kAuto:
    case ReferencePoseKind::kStanding:
    case ReferencePoseKind::kRest:
      return RestPose(skeleton);
    case ReferencePoseKind::kFrame:
      if (spec.frame >= motion.num_frames) {
        return Status::Error("reference_pose.frame " + std::to_string(spec.frame) +
                             " is past the motion's " + std::to_string(motion.num_frames) +
                             " frames");
      }
      return PoseAtFrame(motion, spec.frame);
    case ReferencePoseKind::kPinned:
      break;
  }
  Pose pose = RestPose(skeleton);
  std::vector<std::string> missing;
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    auto it = spec.rotations_deg.find(skeleton.names[j]);
    if (it == spec.rotations_deg.end()) {
      // A rig of the profile's kind with joints the profile never saw (a CMU rig with
      // fingers): those keep their rest rotation, which the caller is told about.
      missing.push_back(skeleton.names[j]);
      continue;
    }
    pose.rotations[j] = EulerToQuaternion(it->second, spec.euler_order);
    auto tr = spec.translations.find(skeleton.names[j]);
    if (tr != spec.translations.end()) pose.translations[j] = tr->second;
  }
  for (const auto& [joint, angles] : spec.rotations_deg) {
    if (skeleton.Find(joint) < 0) {
      return Status::Error("reference_pose.rotations." + joint + ": no such joint in the rig");
    }
  }
  for (const auto& [joint, t] : spec.translations) {
    if (skeleton.Find(joint) < 0) {
      return Status::Error("reference_pose.translations." + joint + ": no such joint in the rig");
    }
  }
  if (!missing.empty() && warnings != nullptr) {
    std::string list;
    for (size_t i = 0; i < missing.size() && i < 8; ++i) list += (i ? ", " : "") + missing[i];
    if (missing.size() > 8) list += ", ...";
    warnings->push_back("reference_pose.rotations has no entry for " +
                        std::to_string(missing.size()) + " joint(s) of the rig (" + list +
                        "): they keep their rest rotation");
  }
  return pose;
}

ReferencePoseSpec PinPose(const Skeleton& skeleton, const Pose& pose, const EulerOrder& order,
                          const std::string& note) {
  ReferencePoseSpec spec;
  spec.kind = ReferencePoseKind::kPinned;
  spec.note = note;
  spec.euler_order = order;
  double scale = 1e-12;
  for (const auto& o : skeleton.offsets) scale = std::max(scale, o.norm());
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    spec.rotations_deg[skeleton.names[j]] = QuaternionToEuler(pose.rotations[j], order);
    // Bandai's position channels repeat the OFFSET (to float noise): those joints keep each
    // clip's own OFFSET instead of a pinned copy.
    if ((pose.translations[j] - skeleton.offsets[j]).norm() > 1e-6 * scale) {
      spec.translations[skeleton.names[j]] = pose.translations[j];
    }
  }
  return spec;
}

}  // namespace anyrig
