// `anyrig bvh`: inspect, convert and describe BVH files.
//
//   anyrig bvh info FILE [--joints]
//   anyrig bvh convert IN -o OUT [--fps N] [--order ZYX] [--portable] [--via-features]
//   anyrig bvh describe FILE [-o joints.yaml]
//   anyrig bvh profile FILE --reference-frame N -o rig.yaml
//
// Exit codes: 0 ok, 1 a problem with the input (the message names file and line), 2 usage.
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "app/cli_args.h"
#include "app/command.h"
#include "skeleton/bvh.h"
#include "skeleton/scene_file.h"
#include "skeleton/canonical.h"
#include "skeleton/describer.h"
#include "skeleton/feature_path.h"
#include "skeleton/features.h"
#include "skeleton/file_io.h"
#include "skeleton/kinematics.h"
#include "skeleton/resample.h"
#include "skeleton/rig_profile.h"
#include "skeleton/root_travel.h"
#include "skeleton/rotation.h"
#include "skeleton/skeleton.h"

namespace anyrig::app {
namespace {

constexpr int kExitOk = 0;
constexpr int kExitInput = 1;
constexpr int kExitUsage = 2;

// Parses args[first..] with the shared option parser; prints the problem and returns false on
// an unknown option or a missing value.
bool ParseOrReport(const std::vector<std::string>& args, size_t first,
                   const std::vector<OptionSpec>& specs, const std::string& command, ParsedArgs* out) {
  Result<ParsedArgs> parsed = app::ParseArgs(args, first, specs);
  if (!parsed.ok()) {
    std::cerr << "anyrig " << command << ": " << parsed.status().message() << "\n";
    return false;
  }
  *out = std::move(parsed).value();
  return true;
}

// ---- Shared helpers

void PrintWarnings(const BvhFile& file) {
  for (const std::string& w : file.warnings) std::cerr << "warning: " << w << "\n";
}

std::string ChannelList(const std::vector<Channel>& channels) {
  std::string out;
  for (Channel c : channels) {
    if (!out.empty()) out += ' ';
    out += ChannelName(c);
  }
  return out.empty() ? "(none)" : out;
}

// Rotation order of a joint's channels ("ZXY"), or "" when it has fewer than three.
std::string RotationOrderName(const std::vector<Channel>& channels) {
  std::string order;
  for (Channel c : channels) {
    if (!IsPositionChannel(c)) order += static_cast<char>('X' + static_cast<int>(c) % 3);
  }
  return order;
}

std::string FormatNumber(double v, int digits = 6) {
  if (v == 0.0) v = 0.0;  // no "-0"
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*g", digits, v);
  return buf;
}

// Where rig profiles are looked up unless --profiles says otherwise.
std::string DefaultProfilesDir() { return std::string(ANYRIG_SOURCE_DIR) + "/configs/rigs"; }

bool IsDirectory(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

// Options every subcommand that builds the canonical form accepts.
std::vector<OptionSpec> ProfileOptions() {
  return {
      {"--profile", "", "YAML", "use this rig profile (default: the matching one from --profiles)"},
      {"--profiles", "", "DIR", "folder of rig profiles (default: " + DefaultProfilesDir() + ")"},
      {"--reference", "", "FROM", "profile (default, as the shipped tokenizer sees a rig: a "
       "matching profile's pinned pose, else rest or frame 0) or standing (derived from the "
       "motion, as models trained with data.reference standing see it)"},
  };
}

// The rig profile for `skeleton`: --profile (as written: a user's override), else the most
// specific match in --profiles (or the default folder when it exists), else the default
// profile (axes detected, unit unknown); --reference standing swaps in the standing intake
// (StandingIntake: the reference derived from the motion).
Result<RigProfile> ChooseProfile(const ParsedArgs& parsed, const Skeleton& skeleton) {
  if (parsed.Has("--profile")) return LoadRigProfile(parsed.Get("--profile"));
  const std::string dir =
      parsed.Has("--profiles") ? parsed.Get("--profiles") : DefaultProfilesDir();
  if (!IsDirectory(dir)) {
    if (parsed.Has("--profiles")) return Status::Error(dir + ": not a folder of rig profiles");
    return parsed.Get("--reference", "profile") == "profile" ? DefaultRigProfile() : StandingIntake();
  }
  Result<std::vector<RigProfile>> profiles = LoadRigProfiles(dir);
  if (!profiles.ok()) return profiles.status();
  const RigProfile* match = FindRigProfile(*profiles, skeleton);
  const RigProfile chosen = match != nullptr ? *match : DefaultRigProfile();
  const std::string reference = parsed.Get("--reference", "profile");
  if (reference == "profile") return chosen;
  if (reference != "standing") {
    return Status::Error("--reference: expected standing or profile, got '" + reference + "'");
  }
  return StandingIntake(chosen);
}

// "+Y" for a unit axis, else the vector.
std::string AxisName(const Eigen::Vector3d& v) {
  for (int a = 0; a < 3; ++a) {
    for (double sign : {1.0, -1.0}) {
      if ((v - sign * Eigen::Vector3d::Unit(a)).norm() < 1e-6) {
        return std::string(sign > 0 ? "+" : "-") + static_cast<char>('X' + a);
      }
    }
  }
  return "[" + FormatNumber(v.x(), 4) + ", " + FormatNumber(v.y(), 4) + ", " +
         FormatNumber(v.z(), 4) + "]";
}

// Descriptions of the canonical rig's joints (the joints the model sees), from its rest pose,
// which is the reference pose in canonical axes.
Result<std::vector<JointDescription>> DescribeCanonical(const CanonicalRig& rig) {
  const WorldMotion rest = RestPoseWorld(rig.skeleton);
  return DescribeJoints(rig.skeleton, rest.positions, rest.end_sites);
}

// ---- bvh info

const std::vector<OptionSpec>& InfoOptions() {
  static const std::vector<OptionSpec> specs = [] {
    std::vector<OptionSpec> v = {
        {"--joints", "", "", "add one line per joint: name, parent, channels, description"},
        {"--clip", "", "NAME", "a character file's clip (default: its first)"},
    };
    for (OptionSpec& o : ProfileOptions()) v.push_back(o);
    return v;
  }();
  return specs;
}

void InfoHelp(std::ostream& out) {
  out << "usage: anyrig bvh info FILE [--joints] [--profile YAML | --profiles DIR]\n\n"
         "Prints what a BVH file holds (joints, channels, frames, fps, duration) and what the\n"
         "canonical form makes of it (rig profile, height, up and forward axis, motion root).\n"
         "Tolerated quirks of the file are warnings on stderr.\n\noptions:\n";
  PrintOptions(out, InfoOptions());
}

int RunInfo(const std::vector<std::string>& args) {
  ParsedArgs parsed;
  if (!ParseOrReport(args, 2, InfoOptions(), "bvh info", &parsed)) return kExitUsage;
  if (parsed.help) {
    InfoHelp(std::cout);
    return kExitOk;
  }
  if (parsed.positional.size() != 1) {
    std::cerr << "anyrig bvh info: expected one FILE, got " << parsed.positional.size() << "\n\n";
    InfoHelp(std::cerr);
    return kExitUsage;
  }
  const std::string& path = parsed.positional[0];
  std::string chosen;
  Result<BvhFile> file = ReadMotionFile(path, parsed.Get("--clip"), &chosen);
  if (!file.ok()) {
    std::cerr << "anyrig bvh info: " << file.status().message() << "\n";
    return kExitInput;
  }
  PrintWarnings(*file);
  const Skeleton& sk = file->skeleton;
  const Motion& motion = file->motion;
  std::ostringstream character;
  if (IsSceneFile(path)) {
    // A character: its meshes and clips besides the armature.
    Result<SceneFile> scene = ReadSceneFile(path);
    if (!scene.ok()) {
      std::cerr << "anyrig bvh info: " << scene.status().message() << "\n";
      return kExitInput;
    }
    character << "character:     " << scene->meshes << " meshes (" << scene->skinned_meshes
              << " skinned), " << scene->materials << " materials; " << scene->up_note << "\n";
    character << "clips:         " << scene->clips.size();
    for (const SceneClip& c : scene->clips) character << "\n  " << c.name << " (" << FormatNumber(c.seconds, 4) << " s)";
    character << "\nread:          " << chosen << "\n";
  }
  size_t num_channels = 0, with_positions = 0;
  std::map<std::string, int> orders;
  for (int j = 0; j < sk.num_joints(); ++j) {
    num_channels += sk.channels[j].size();
    if (sk.HasPositionChannels(j)) ++with_positions;
    ++orders[RotationOrderName(sk.channels[j])];
  }
  std::ostringstream out;
  out << "file:          " << path << "\n" << character.str();
  out << "joints:        " << sk.num_joints() << " (root " << sk.names[0] << ", "
      << sk.end_sites.size() << " End Sites)\n";
  out << "channels:      " << num_channels << " per frame; " << with_positions
      << " joints with position channels; rotation order";
  for (const auto& [order, count] : orders) {
    out << " " << (order.empty() ? "none" : order) << " x" << count;
  }
  out << "\n";
  out << "frames:        " << motion.num_frames
      << (motion.num_frames == 0 ? " (a rig without motion)" : "") << "\n";
  out << "fps:           " << FormatNumber(motion.fps) << " (Frame Time "
      << FormatNumber(1.0 / motion.fps) << " s)\n";
  out << "duration:      " << FormatNumber(motion.num_frames / motion.fps, 5) << " s\n";
  Result<RigProfile> profile = ChooseProfile(parsed, sk);
  if (!profile.ok()) {
    std::cerr << "anyrig bvh info: " << profile.status().message() << "\n";
    return kExitInput;
  }
  Result<CanonicalRig> rig = MakeCanonicalRig(sk, motion, *profile);
  std::vector<JointDescription> descriptions;
  if (rig.ok()) {
    out << "rig profile:   " << rig->profile_name
        << (profile->file.empty() ? std::string(" (built in)") : " (" + profile->file + ")")
        << "\n";
    out << "height:        " << FormatNumber(rig->height) << " units";
    if (rig->cm_per_unit) out << " (" << FormatNumber(rig->height * *rig->cm_per_unit, 4) << " cm)";
    out << ", reference pose: " << rig->reference_source << "\n";
    out << "up axis:       " << AxisName(rig->up) << " (" << rig->up_source << ")\n";
    out << "forward axis:  " << AxisName(rig->forward) << " (" << rig->forward_source << ")\n";
    out << "motion root:   " << sk.names[rig->motion_root] << " (joint " << rig->motion_root;
    if (rig->motion_root > 0) out << "; " << rig->motion_root << " static ancestor(s) folded";
    out << ")\n";
    if (parsed.Has("--joints")) {
      Result<std::vector<JointDescription>> described = DescribeCanonical(*rig);
      if (described.ok()) {
        descriptions = std::move(described).value();
      } else {
        std::cerr << "warning: joint descriptions: " << described.status().message() << "\n";
      }
    }
  } else {
    // A rig the canonical form cannot handle still has a readable BVH: say why, go on.
    std::cerr << "warning: canonical form: " << rig.status().message() << "\n";
    out << "height:        unknown (no canonical form)\nup axis:       unknown\nmotion root:   "
           "unknown\n";
  }
  out << "warnings:      " << file->warnings.size() << "\n";
  if (parsed.Has("--joints")) {
    out << "\n";
    for (int j = 0; j < sk.num_joints(); ++j) {
      out << "  " << j << "  " << sk.names[j] << "  parent "
          << (sk.parents[j] < 0 ? std::string("-") : sk.names[sk.parents[j]]) << "  channels "
          << ChannelList(sk.channels[j]);
      const int k = rig.ok() ? j - rig->motion_root : -1;
      if (rig.ok() && k < 0) {
        out << "  (static ancestor of the motion root, folded)";
      } else if (k >= 0 && k < static_cast<int>(descriptions.size())) {
        out << "  \"" << descriptions[k].text << "\"";
      }
      out << "\n";
    }
  }
  std::cout << out.str();
  return kExitOk;
}

// ---- bvh convert

const std::vector<OptionSpec>& ConvertOptions() {
  static const std::vector<OptionSpec> specs = [] {
    std::vector<OptionSpec> v = {
        {"--output", "-o", "OUT", "output BVH file (required; written atomically)"},
        {"--fps", "", "N", "resample to N frames per second (default: keep the source fps)"},
        {"--order", "", "ORDER",
         "Euler order for every joint, e.g. ZYX (default: each joint's own)"},
        {"--portable", "", "",
         "unique names without spaces, position channels only where translation moves\n" +
             std::string(27, ' ') + "(default: keep the source layout)"},
        {"--precision", "", "D",
         "significant digits of the numbers written (default: " +
             std::to_string(BvhWriteOptions{}.precision) + ")"},
        {"--via-features", "", "",
         "pass the motion through canonical form and motion features and back\n" +
             std::string(27, ' ') + "(checks the feature inverse on this rig)"},
        {"--root-travel", "", "",
         "an in-place locomotion loop gets root travel from its stance feet\n" +
             std::string(27, ' ') + "(as the training data does; other clips are kept)"},
    };
    for (OptionSpec& o : ProfileOptions()) v.push_back(o);
    return v;
  }();
  return specs;
}

// BVH -> canonical form -> 26-D features -> 14-D output -> motion -> source rig, and a line
// on stderr with the largest joint position change (a check of the whole inverse chain).
Result<Motion> ThroughFeatures(const ParsedArgs& parsed, const Skeleton& skeleton,
                               const Motion& motion, const std::string& name) {
  Result<RigProfile> profile = ChooseProfile(parsed, skeleton);
  if (!profile.ok()) return profile.status();
  Result<FeatureClip> clip = EncodeClip(skeleton, motion, *profile, name);
  if (!clip.ok()) return clip.status();
  Result<Motion> back = DecodeClip(*clip, DynamicToOutput(clip->features));
  if (!back.ok()) return back.status().WithPrefix(name);
  const double worst = LargestJointDistance(skeleton, motion, *back);
  std::cerr << "via features (profile " << clip->rig.profile_name
            << "): largest joint position change " << FormatNumber(worst / clip->rig.height, 3)
            << " of the rig height\n";
  return back;
}

// In-place loops (Quaternius) -> the root moves over the ground so the stance feet stay
// planted (skeleton/root_travel.h); any other clip is returned as it is.
Result<Motion> WithRootTravel(const ParsedArgs& parsed, const Skeleton& skeleton,
                              const Motion& motion, const std::string& name) {
  Result<RigProfile> profile = ChooseProfile(parsed, skeleton);
  if (!profile.ok()) return profile.status();
  Result<CanonicalRig> rig = MakeCanonicalRig(skeleton, motion, *profile);
  if (!rig.ok()) return rig.status().WithPrefix(name);
  const double ground = EstimateGroundLevel(*rig, motion);
  const Motion canonical = ToCanonical(*rig, motion, ground);
  if (!IsInPlaceLocomotion(rig->skeleton, canonical)) {
    std::cerr << "root travel: " << name << " is not an in-place locomotion loop; kept as it is\n";
    return motion;
  }
  const Motion moved = AddRootTravel(rig->skeleton, canonical);
  const Motion folded = FoldedTrack(*rig, motion);
  const int last = moved.num_frames - 1;
  std::cerr << "root travel: " << name << " now travels "
            << FormatNumber((moved.translation(last, 0) - moved.translation(0, 0)).norm() /
                                (last / motion.fps), 3)
            << " rig heights per second\n";
  return FromCanonical(*rig, moved, ground, &folded);
}

void ConvertHelp(std::ostream& out) {
  out << "usage: anyrig bvh convert IN -o OUT [--fps N] [--order ZYX] [--portable] "
         "[--via-features] [--root-travel]\n\n"
         "Reads IN and writes it as OUT. By default the source layout (names, channel lists and\n"
         "orders, OFFSETs, End Sites) is kept, so OUT re-reads to the same joint positions.\n\n"
         "options:\n";
  PrintOptions(out, ConvertOptions());
}

int RunConvert(const std::vector<std::string>& args) {
  ParsedArgs parsed;
  if (!ParseOrReport(args, 2, ConvertOptions(), "bvh convert", &parsed)) return kExitUsage;
  if (parsed.help) {
    ConvertHelp(std::cout);
    return kExitOk;
  }
  if (parsed.positional.size() != 1 || !parsed.Has("--output") || parsed.Get("--output").empty()) {
    std::cerr << "anyrig bvh convert: expected one input file and -o OUT\n\n";
    ConvertHelp(std::cerr);
    return kExitUsage;
  }
  BvhWriteOptions write;
  write.keep_layout = !parsed.Has("--portable");
  if (parsed.Has("--order")) {
    Result<EulerOrder> order = ParseEulerOrder(parsed.Get("--order"));
    if (!order.ok()) {
      std::cerr << "anyrig bvh convert: --order: " << order.status().message() << "\n";
      return kExitUsage;
    }
    write.euler_order = EulerOrderName(*order);
  }
  if (parsed.Has("--precision")) {
    const std::string text = parsed.Get("--precision");
    int digits = 0;
    if (!ParseInteger(text, 1, 17, &digits)) {
      std::cerr << "anyrig bvh convert: --precision must be an integer 1..17, got '" << text
                << "'\n";
      return kExitUsage;
    }
    write.precision = digits;
  }
  std::optional<double> fps;
  if (parsed.Has("--fps")) {
    const std::string text = parsed.Get("--fps");
    double v = 0;
    if (!ParseNumber(text, &v) || v <= 0.0 || v > 10000.0) {
      std::cerr << "anyrig bvh convert: --fps must be a positive number up to 10000, got '" << text
                << "'\n";
      return kExitUsage;
    }
    fps = v;
  }
  const std::string& in = parsed.positional[0];
  const std::string out = parsed.Get("--output");
  Result<BvhFile> file = ReadMotionFile(in);
  if (!file.ok()) {
    std::cerr << "anyrig bvh convert: " << file.status().message() << "\n";
    return kExitInput;
  }
  PrintWarnings(*file);
  const bool needs_motion =
      fps.has_value() || parsed.Has("--via-features") || parsed.Has("--root-travel");
  if (needs_motion && file->motion.num_frames == 0) {
    std::cerr << "anyrig bvh convert: " << in << ": the file has no motion (Frames: 0); "
              << (fps ? "--fps" : parsed.Has("--via-features") ? "--via-features" : "--root-travel")
              << " needs frames\n";
    return kExitInput;
  }
  Motion motion = file->motion;
  if (fps) {
    Result<Motion> resampled = ResampleMotion(motion, *fps);
    if (!resampled.ok()) {
      std::cerr << "anyrig bvh convert: " << in << ": --fps: " << resampled.status().message()
                << "\n";
      return kExitInput;
    }
    motion = std::move(resampled).value();
    if (motion.num_frames == 0) {
      std::cerr << "anyrig bvh convert: " << in << ": --fps " << *fps << " leaves no frames\n";
      return kExitInput;
    }
  }
  if (parsed.Has("--root-travel")) {
    Result<Motion> moved = WithRootTravel(parsed, file->skeleton, motion, in);
    if (!moved.ok()) {
      std::cerr << "anyrig bvh convert: " << moved.status().message() << "\n";
      return kExitInput;
    }
    motion = std::move(moved).value();
  }
  if (parsed.Has("--via-features")) {
    Result<Motion> through = ThroughFeatures(parsed, file->skeleton, motion, in);
    if (!through.ok()) {
      std::cerr << "anyrig bvh convert: " << through.status().message() << "\n";
      return kExitInput;
    }
    motion = std::move(through).value();
  }
  const Status written = WriteBvhFile(out, file->skeleton, motion, write);
  if (!written.ok()) {
    std::cerr << "anyrig bvh convert: " << written.message() << "\n";
    return kExitInput;
  }
  std::cerr << "wrote " << out << ": " << file->skeleton.num_joints() << " joints, "
            << motion.num_frames << " frames at " << FormatNumber(motion.fps) << " fps\n";
  return kExitOk;
}

// ---- bvh describe

const std::vector<OptionSpec>& DescribeOptions() {
  static const std::vector<OptionSpec> specs = [] {
    std::vector<OptionSpec> v = {
        {"--output", "-o", "YAML",
         "write the descriptions as an editable YAML file (default: print)"},
    };
    for (OptionSpec& o : ProfileOptions()) v.push_back(o);
    return v;
  }();
  return specs;
}

void DescribeHelp(std::ostream& out) {
  out << "usage: anyrig bvh describe FILE [-o joints.yaml]\n\n"
         "Describes every joint of the rig in neutral, functional English (the text the model\n"
         "reads as each joint's static feature). The YAML output can be edited and used as an\n"
         "override file.\n\noptions:\n";
  PrintOptions(out, DescribeOptions());
}

int RunDescribe(const std::vector<std::string>& args) {
  ParsedArgs parsed;
  if (!ParseOrReport(args, 2, DescribeOptions(), "bvh describe", &parsed)) return kExitUsage;
  if (parsed.help) {
    DescribeHelp(std::cout);
    return kExitOk;
  }
  if (parsed.positional.size() != 1) {
    std::cerr << "anyrig bvh describe: expected one FILE, got " << parsed.positional.size()
              << "\n\n";
    DescribeHelp(std::cerr);
    return kExitUsage;
  }
  Result<BvhFile> file = ReadMotionFile(parsed.positional[0]);
  if (!file.ok()) {
    std::cerr << "anyrig bvh describe: " << file.status().message() << "\n";
    return kExitInput;
  }
  PrintWarnings(*file);
  const std::string& path = parsed.positional[0];
  Result<RigProfile> profile = ChooseProfile(parsed, file->skeleton);
  if (!profile.ok()) {
    std::cerr << "anyrig bvh describe: " << profile.status().message() << "\n";
    return kExitInput;
  }
  Result<CanonicalRig> rig = MakeCanonicalRig(file->skeleton, file->motion, *profile);
  if (!rig.ok()) {
    std::cerr << "anyrig bvh describe: " << path << ": canonical form: " << rig.status().message()
              << "\n";
    return kExitInput;
  }
  Result<std::vector<JointDescription>> descriptions = DescribeCanonical(*rig);
  if (!descriptions.ok()) {
    std::cerr << "anyrig bvh describe: " << path << ": " << descriptions.status().message() << "\n";
    return kExitInput;
  }
  if (parsed.Has("--output")) {
    const std::string out = parsed.Get("--output");
    const Status s =
        WriteDescriptionsYamlFile(out, rig->skeleton, *descriptions, rig->profile_name);
    if (!s.ok()) {
      std::cerr << "anyrig bvh describe: " << s.message() << "\n";
      return kExitInput;
    }
    std::cerr << "wrote " << out << ": " << descriptions->size() << " joint descriptions\n";
  } else {
    std::cout << WriteDescriptionsYaml(rig->skeleton, *descriptions, rig->profile_name);
  }
  return kExitOk;
}

// ---- bvh profile

const std::vector<OptionSpec>& ProfileCommandOptions() {
  static const std::vector<OptionSpec> specs = [] {
    std::vector<OptionSpec> v = {
        {"--output", "-o", "YAML", "the rig profile to write (required; written atomically)"},
        {"--reference-frame", "", "N",
         "pin frame N of FILE as the rig's reference pose (default: rest where plausible, "
         "else frame 0)"},
        {"--name", "", "NAME", "profile name (default: the matching profile's, else the file stem)"},
        {"--cm-per-unit", "", "X", "centimetres per source unit (default: the matching profile's)"},
    };
    for (OptionSpec& o : ProfileOptions()) v.push_back(o);
    return v;
  }();
  return specs;
}

void ProfileCommandHelp(std::ostream& out) {
  out << "usage: anyrig bvh profile FILE --reference-frame N -o rig.yaml [options]\n\n"
         "Writes a rig profile (configs/rigs/*.yaml) for FILE's rig that pins its reference\n"
         "pose, the pose every canonical rotation is measured from, so that every clip of the\n"
         "rig shares it. The model learned human rigs whose reference is a standing pose with\n"
         "the arms down; a human rig whose BVH rest pose is a T-pose reads best with a standing\n"
         "frame pinned. The match rules, unit and axes come from the profile FILE matches now\n"
         "(only its rules that accept FILE's hierarchy), else a rule is made from FILE. The\n"
         "profile is checked on FILE before it is written.\n\noptions:\n";
  PrintOptions(out, ProfileCommandOptions());
}

// A match rule for `skeleton`: root, joint count, four joint names spread over the rig, and
// the rest extent (loose: files of one rig differ in End Sites).
RigMatchRule RuleFor(const Skeleton& skeleton) {
  RigMatchRule rule;
  rule.root = skeleton.names[0];
  rule.num_joints = skeleton.num_joints();
  const int n = skeleton.num_joints();
  for (int i = 1; i <= 4 && i < n; ++i) {
    const std::string& name = skeleton.names[(i * n) / 5];
    if (std::find(rule.joint_names.begin(), rule.joint_names.end(), name) ==
        rule.joint_names.end()) {
      rule.joint_names.push_back(name);
    }
  }
  rule.rest_extent = RestExtent(skeleton);
  rule.extent_tolerance = 0.25;
  return rule;
}

std::string FileStem(const std::string& path) {
  std::string stem = path.substr(path.find_last_of('/') + 1);
  const size_t dot = stem.find_last_of('.');
  return dot == std::string::npos ? stem : stem.substr(0, dot);
}

int RunProfileCommand(const std::vector<std::string>& args) {
  ParsedArgs parsed;
  if (!ParseOrReport(args, 2, ProfileCommandOptions(), "bvh profile", &parsed)) return kExitUsage;
  if (parsed.help) {
    ProfileCommandHelp(std::cout);
    return kExitOk;
  }
  if (parsed.positional.size() != 1 || !parsed.Has("--output")) {
    std::cerr << "anyrig bvh profile: expected one FILE and -o YAML\n\n";
    ProfileCommandHelp(std::cerr);
    return kExitUsage;
  }
  const std::string& path = parsed.positional[0];
  const std::string out = parsed.Get("--output");
  Result<BvhFile> file = ReadMotionFile(path);
  if (!file.ok()) {
    std::cerr << "anyrig bvh profile: " << file.status().message() << "\n";
    return kExitInput;
  }
  PrintWarnings(*file);
  const Skeleton& sk = file->skeleton;
  Result<RigProfile> base = ChooseProfile(parsed, sk);
  if (!base.ok()) {
    std::cerr << "anyrig bvh profile: " << base.status().message() << "\n";
    return kExitInput;
  }
  RigProfile profile = *base;
  profile.file.clear();
  profile.match.clear();
  for (const RigMatchRule& rule : base->match) {
    if (rule.Matches(sk)) profile.match.push_back(rule);
  }
  if (profile.match.empty()) profile.match.push_back(RuleFor(sk));
  if (parsed.Has("--name")) {
    profile.name = parsed.Get("--name");
  } else if (base->file.empty()) {
    profile.name = FileStem(path);
  }
  if (parsed.Has("--cm-per-unit")) {
    const std::string text = parsed.Get("--cm-per-unit");
    double cm = 0;
    if (!ParseNumber(text, &cm) || cm <= 0.0) {
      std::cerr << "anyrig bvh profile: --cm-per-unit must be a positive number, got '" << text
                << "'\n";
      return kExitUsage;
    }
    profile.cm_per_unit = cm;
  }
  if (parsed.Has("--reference-frame")) {
    const std::string text = parsed.Get("--reference-frame");
    int frame = 0;
    if (!ParseInteger(text, 0, 1000000000, &frame)) {
      std::cerr << "anyrig bvh profile: --reference-frame must be a frame number, got '" << text
                << "'\n";
      return kExitUsage;
    }
    if (frame >= file->motion.num_frames) {
      std::cerr << "anyrig bvh profile: " << path << ": --reference-frame " << frame
                << " is past the file's " << file->motion.num_frames << " frames; nothing written\n";
      return kExitInput;
    }
    // Angles in the file's own rotation order, so they read like its MOTION lines.
    Result<EulerOrder> order = ParseEulerOrder(RotationOrderName(sk.channels[0]));
    profile.reference_pose =
        PinPose(sk, PoseAtFrame(file->motion, static_cast<int>(frame)), order.ok() ? *order : EulerOrder{2, 0, 1},
                FileStem(path) + ".bvh frame " + std::to_string(frame));
  } else {
    profile.reference_pose = ReferencePoseSpec();  // auto
  }
  // Check it before writing: it reads back, matches FILE and gives FILE a canonical form.
  const std::string yaml = "# Rig profile for the '" + profile.name +
                           "' skeleton; written by `anyrig bvh profile " + FileStem(path) +
                           ".bvh`; see skeleton/rig_profile.h.\n" + RigProfileToYaml(profile);
  Result<RigProfile> again = ParseRigProfile(yaml, out);
  if (!again.ok() || !again->Matches(sk)) {
    std::cerr << "anyrig bvh profile: " << out << ": the profile made for " << path
              << (again.ok() ? " does not match it" : " does not read back: " +
                                                          again.status().message())
              << "; nothing written\n";
    return kExitInput;
  }
  Result<CanonicalRig> rig = MakeCanonicalRig(sk, file->motion, *again);
  if (!rig.ok()) {
    std::cerr << "anyrig bvh profile: " << path << ": canonical form with the new profile: "
              << rig.status().message() << "; nothing written\n";
    return kExitInput;
  }
  const Status written = WriteFileAtomically(out, yaml);
  if (!written.ok()) {
    std::cerr << "anyrig bvh profile: " << written.message() << "\n";
    return kExitInput;
  }
  std::cerr << "wrote " << out << ": profile '" << profile.name << "', reference pose "
            << rig->reference_source << ", height " << FormatNumber(rig->height) << " units\n";
  return kExitOk;
}

// ---- bvh

void BvhHelp(std::ostream& out) {
  out << "usage: anyrig bvh SUBCOMMAND [options]\n\n"
         "subcommands:\n"
         "  info FILE [--joints]          what a BVH file holds\n"
         "  convert IN -o OUT [options]   rewrite a BVH file (layout, Euler order, fps)\n"
         "  describe FILE [-o YAML]       describe every joint in English\n"
         "  profile FILE -o YAML          a rig profile with a pinned reference pose\n\n"
         "Run 'anyrig bvh SUBCOMMAND --help' for its options.\n";
}

int RunBvh(const std::vector<std::string>& args) {
  if (args.size() < 2) {
    BvhHelp(std::cerr);
    return kExitUsage;
  }
  const std::string& sub = args[1];
  if (sub == "--help" || sub == "-h" || sub == "help") {
    BvhHelp(std::cout);
    return kExitOk;
  }
  if (sub == "info") return RunInfo(args);
  if (sub == "convert") return RunConvert(args);
  if (sub == "describe") return RunDescribe(args);
  if (sub == "profile") return RunProfileCommand(args);
  std::cerr << "anyrig bvh: unknown subcommand '" << sub << "'\n\n";
  BvhHelp(std::cerr);
  return kExitUsage;
}

const CommandRegistration kBvh{"bvh", "read, convert, describe and profile BVH files", RunBvh};

}  // namespace
}  // namespace anyrig::app
