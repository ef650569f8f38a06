// Rig report: for one clip of every rig (manifest `skeleton` value) prints joints, height,
// unit, motion root, axes, reference pose, ground, frames, fps, the canonical round-trip
// error and the direction the clip travels in canonical form, relative to the root's facing
// in frame 0 (0 deg = straight ahead; only forward locomotion clips should be near 0).
//
//   rig_report [--data DIR] [--profiles DIR] [--all]        table (--all: every clip)
//   rig_report --write-profiles DIR                          (re)generate configs/rigs/*.yaml
//
// --write-profiles pins each rig's reference pose from one chosen clip (Quaternius: its Idle
// clip; Bandai: walk_normal_001; ACCAD: A1_Stand; all frame 0) unless the rig's BVH rest pose
// is plausible (then `from: rest`), so every clip of a rig gets the same canonical rest pose.
// Profiles written by `anyrig bvh profile` (configs/rigs/cmu*.yaml) are kept.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "skeleton/bvh.h"
#include "skeleton/canonical.h"
#include "skeleton/kinematics.h"
#include "skeleton/rig_profile.h"
#include "skeleton/rotation.h"

namespace {

using anyrig::CanonicalRig;
using anyrig::Motion;
using anyrig::RigProfile;
using anyrig::Skeleton;

struct Clip {
  std::string file;
  std::string source;
};

// The value of "key": "..." in one manifest line (the manifest is flat JSON, no escapes used
// in these fields).
std::string JsonField(const std::string& line, const std::string& key) {
  const std::string tag = "\"" + key + "\": \"";
  const size_t at = line.find(tag);
  if (at == std::string::npos) return "";
  const size_t start = at + tag.size();
  return line.substr(start, line.find('"', start) - start);
}

std::string Stem(const std::string& file) { return std::filesystem::path(file).stem().string(); }

// The clip the table shows: a forward locomotion clip where there is one.
bool IsForwardLocomotion(const std::string& file);

const Clip& ReportClip(const std::vector<Clip>& clips) {
  for (const Clip& c : clips) {
    if (Stem(c.file).find("walk_normal_001") != std::string::npos) return c;
  }
  for (const Clip& c : clips) {
    if (IsForwardLocomotion(c.file)) return c;
  }
  for (const char* want :
       {"walk_normal_001", "__Walk", "_Walk", "Walk", "__Run", "Run", "Gallop"}) {
    for (const Clip& c : clips) {
      if (Stem(c.file).find(want) != std::string::npos) return c;
    }
  }
  return clips.front();
}

bool IsForwardLocomotion(const std::string& file) {
  const std::string stem = Stem(file);
  for (const char* bad :
       {"back", "Back", "left", "Left", "right", "Right",  "turn",    "Turn",   "Trun",  "Change",
        "Stop", "Side", "Hop",  "Leap", "Jump",  "toIdle", "Holding", "Crouch", "Stand", "Crawl"}) {
    if (stem.find(bad) != std::string::npos) return false;
  }
  return stem.find("Walk") != std::string::npos || stem.find("walk") != std::string::npos ||
         stem.find("Run") != std::string::npos || stem.find("_run_") != std::string::npos ||
         stem.find("Gallop") != std::string::npos;
}

// Reference clip for --write-profiles.
const Clip& ReferenceClip(const std::string& rig, const std::vector<Clip>& clips) {
  static const std::map<std::string, std::string> kChosen = {
      {"bandai", "dataset-1_walk_normal_001"}, {"accad", "Male1_A1_Stand"}};
  auto it = kChosen.find(rig);
  for (const Clip& c : clips) {
    if (it != kChosen.end() && Stem(c.file) == it->second) return c;
  }
  for (const char* want : {"__Idle", "_Idle"}) {
    for (const Clip& c : clips) {
      const std::string stem = Stem(c.file);
      const size_t at = stem.find(want);
      if (at != std::string::npos && at + std::string(want).size() == stem.size()) return c;
    }
  }
  for (const Clip& c : clips) {
    if (Stem(c.file).find("Idle") != std::string::npos) return c;
  }
  return clips.front();
}

std::string AxisName(const Eigen::Vector3d& v) {
  int best = 0;
  for (int a = 1; a < 3; ++a) {
    if (std::abs(v[a]) > std::abs(v[best])) best = a;
  }
  char buffer[48];
  if (std::abs(std::abs(v[best]) - 1.0) < 1e-6) {
    std::snprintf(buffer, sizeof(buffer), "%c%c", v[best] > 0 ? '+' : '-', 'X' + best);
  } else {
    std::snprintf(buffer, sizeof(buffer), "(%.2f,%.2f,%.2f)", v.x(), v.y(), v.z());
  }
  return buffer;
}

double UnitFor(const std::string& rig, const std::string& source) {
  if (rig == "cmu") return 5.644;
  if (rig == "cmu-salsa") return 100.0;
  if (source.rfind("quaternius", 0) == 0) return 0.0;  // unknown
  return 1.0;                                          // Bandai, ACCAD, CC3, Daz: centimetres
}

// Largest distance between source and round-tripped world points, over height: joints from
// the motion root on (folded ancestors that move come back still, by design) and End Sites.
double RoundTripError(const CanonicalRig& rig, const Motion& motion, double ground) {
  const Motion back = anyrig::FromCanonical(rig, anyrig::ToCanonical(rig, motion, ground), ground);
  const anyrig::WorldMotion a = anyrig::ForwardKinematics(rig.source, motion);
  const anyrig::WorldMotion b = anyrig::ForwardKinematics(rig.source, back);
  double worst = 0;
  for (int t = 0; t < a.num_frames; ++t) {
    for (int j = rig.motion_root; j < a.num_joints; ++j) {
      worst = std::max(worst, (a.position(t, j) - b.position(t, j)).norm());
    }
  }
  for (size_t i = 0; i < a.end_sites.size(); ++i) {
    worst = std::max(worst, (a.end_sites[i] - b.end_sites[i]).norm());
  }
  return worst / rig.height;
}

int WriteProfiles(const std::string& data, const std::vector<std::string>& order,
                  const std::map<std::string, std::vector<Clip>>& rigs, const std::string& out) {
  std::filesystem::create_directories(out);
  for (const std::string& name : order) {
    // A profile made by `anyrig bvh profile` (a reference frame chosen by hand: CMU's T-pose
    // rest against the arms-down references of the other human rigs) is kept as it is.
    {
      std::ifstream existing(out + "/" + name + ".yaml");
      std::string first_line;
      if (std::getline(existing, first_line) &&
          first_line.find("written by `anyrig bvh profile") != std::string::npos) {
        std::cout << "kept " << out << "/" << name << ".yaml (" << first_line.substr(2) << ")\n";
        continue;
      }
    }
    const std::vector<Clip>& clips = rigs.at(name);
    const Clip& ref_clip = ReferenceClip(name, clips);
    auto ref = anyrig::ReadBvhFile(data + "/" + ref_clip.file);
    if (!ref.ok()) {
      std::cerr << ref.status().message() << "\n";
      return 1;
    }
    RigProfile profile;
    profile.name = name;
    const double unit = UnitFor(name, ref_clip.source);
    if (unit > 0) profile.cm_per_unit = unit;
    // One match rule per distinct hierarchy among the rig's clips (CMU has two namings).
    std::map<std::vector<std::string>, std::vector<Skeleton>> layouts;
    anyrig::BvhReadOptions header_only;
    header_only.read_motion = false;
    for (const Clip& c : clips) {
      auto file = anyrig::ReadBvhFile(data + "/" + c.file, header_only);
      if (!file.ok()) {
        std::cerr << file.status().message() << "\n";
        return 1;
      }
      layouts[file->skeleton.names].push_back(file->skeleton);
    }
    for (const auto& [names, skeletons] : layouts) {
      anyrig::RigMatchRule rule;
      rule.root = names[0];
      rule.num_joints = static_cast<int>(names.size());
      for (int i : {1, static_cast<int>(names.size()) / 3, 2 * static_cast<int>(names.size()) / 3,
                    static_cast<int>(names.size()) - 1}) {
        if (i > 0 && i < static_cast<int>(names.size()) &&
            std::find(rule.joint_names.begin(), rule.joint_names.end(), names[i]) ==
                rule.joint_names.end()) {
          rule.joint_names.push_back(names[i]);
        }
      }
      // The rest-pose box tells apart rigs that share joint names (Bull and Cow, Deer and
      // Alpaca), where it is the same in every clip of the rig.
      const Eigen::Vector3d extent = anyrig::RestExtent(skeletons[0]);
      bool stable = true;
      for (const Skeleton& s : skeletons) {
        stable &= (anyrig::RestExtent(s) - extent).norm() <= 1e-4 * extent.maxCoeff();
      }
      if (stable && ref_clip.source.rfind("quaternius", 0) == 0) {
        rule.rest_extent = extent;
      } else {
        // Subjects differ in size, units do not: a loose box still tells the Daz rig (cm)
        // from the same-named salsa rig (metre-like).
        double spread = 0;
        for (const Skeleton& s : skeletons) {
          spread = std::max(
              spread, (anyrig::RestExtent(s) - extent).cwiseAbs().maxCoeff() / extent.maxCoeff());
        }
        if (spread < 0.5) {  // Bandai's box holds each take's start position: no use
          rule.rest_extent = extent;
          rule.extent_tolerance = spread + 0.25;
        }
      }
      profile.match.push_back(rule);
    }
    const Skeleton& skeleton = ref->skeleton;
    const Motion& motion = ref->motion;
    auto root = anyrig::FindMotionRoot(skeleton, motion);
    if (root.ok() && *root != 0) profile.motion_root = skeleton.names[*root];
    if (anyrig::IsPlausibleRestPose(skeleton, motion)) {
      profile.reference_pose.kind = anyrig::ReferencePoseKind::kRest;
      profile.reference_pose.note =
          "BVH rest pose (checked plausible on " + Stem(ref_clip.file) + ")";
    } else {
      profile.reference_pose = anyrig::PinPose(skeleton, anyrig::PoseAtFrame(motion, 0), {2, 0, 1},
                                               ref_clip.file + " frame 0");
    }
    // Files of one rig can disagree on End Sites (Bandai: 0 or 5-10 cm), which moves the
    // measured height; where the clips share every joint offset below the motion root, pin
    // the largest height so all clips of the rig scale alike.
    {
      bool same_bones = true;
      double tallest = 0;
      const int first = root.ok() ? *root + 1 : 1;
      for (const Clip& c : clips) {
        auto file = anyrig::ReadBvhFile(data + "/" + c.file);
        if (!file.ok() || file->skeleton.names != skeleton.names) {
          same_bones = false;
          break;
        }
        // Tolerance: 0.1% of the largest bone (Bandai files differ by 0.04 cm here and there).
        double scale = 0;
        for (int j = first; j < skeleton.num_joints(); ++j) {
          scale = std::max(scale, skeleton.offsets[j].norm());
        }
        for (int j = first; j < skeleton.num_joints(); ++j) {
          same_bones &= (file->skeleton.offsets[j] - skeleton.offsets[j]).norm() <= 1e-3 * scale;
        }
        auto rig = anyrig::MakeCanonicalRig(file->skeleton, file->motion, profile);
        if (!rig.ok()) {
          same_bones = false;
          break;
        }
        tallest = std::max(tallest, rig->measured_height);
      }
      if (same_bones && clips.size() > 1) profile.height = tallest;
    }
    // Quaternius clips are in-place loops that share one world frame; where the reference
    // pose is turned away from the way the Walk/Run clip goes, pin the forward axis to it.
    if (ref_clip.source.rfind("quaternius", 0) == 0) {
      for (const Clip& c : clips) {
        if (!IsForwardLocomotion(c.file)) continue;
        auto walk = anyrig::ReadBvhFile(data + "/" + c.file);
        if (!walk.ok()) break;
        auto rig = anyrig::MakeCanonicalRig(walk->skeleton, walk->motion, profile);
        if (!rig.ok()) break;
        const double ground = anyrig::EstimateGroundLevel(*rig, walk->motion);
        const Eigen::Vector3d travel = anyrig::EstimateGroundTravel(
            rig->skeleton, anyrig::ToCanonical(*rig, walk->motion, ground));
        if (travel.norm() < 1e-3) break;
        const double angle = std::atan2(travel.x(), travel.z()) * 180.0 / M_PI;
        if (std::abs(angle) > 10.0) {
          Eigen::Vector3d forward = rig->source_to_canonical.transpose() * travel.normalized();
          for (int a = 0; a < 3; ++a) {
            if (std::abs(std::abs(forward[a]) - 1.0) < 0.02) {
              forward = (forward[a] > 0 ? 1.0 : -1.0) * Eigen::Vector3d::Unit(a);
            }
          }
          profile.forward = forward;
          std::cout << name << ": reference pose faces " << angle << " deg off " << Stem(c.file)
                    << "'s travel; forward pinned to " << AxisName(forward) << "\n";
        }
        break;
      }
    }
    const std::string path = out + "/" + name + ".yaml";
    const std::string tmp = path + ".tmp";
    {
      std::ofstream file(tmp, std::ios::binary);
      file << "# Rig profile for the '" << name << "' skeleton of the shared data set.\n"
           << "# Generated by bench/rig_report --write-profiles; see skeleton/rig_profile.h.\n"
           << anyrig::RigProfileToYaml(profile);
      if (!file) {
        std::cerr << tmp << ": write failed\n";
        return 1;
      }
    }
    std::filesystem::rename(tmp, path);
    std::cout << "wrote " << path
              << " (reference: " << anyrig::ReferencePoseKindName(profile.reference_pose.kind)
              << ", " << profile.match.size() << " match rule(s))\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = std::string(ANYRIG_SHARED_DIR) + "/data";
  std::string profiles_dir = std::string(ANYRIG_SOURCE_DIR) + "/configs/rigs";
  std::string write_dir;
  bool all = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--data" && i + 1 < argc) {
      data = argv[++i];
    } else if (arg == "--profiles" && i + 1 < argc) {
      profiles_dir = argv[++i];
    } else if (arg == "--write-profiles" && i + 1 < argc) {
      write_dir = argv[++i];
    } else if (arg == "--all") {
      all = true;
    } else {
      std::cerr << "usage: rig_report [--data DIR] [--profiles DIR] [--all] "
                   "[--write-profiles DIR]\n";
      return 2;
    }
  }
  std::ifstream manifest(data + "/manifest.jsonl");
  if (!manifest) {
    std::cerr << data << "/manifest.jsonl: cannot open\n";
    return 1;
  }
  std::vector<std::string> order;
  std::map<std::string, std::vector<Clip>> rigs;
  for (std::string line; std::getline(manifest, line);) {
    const std::string rig = JsonField(line, "skeleton");
    if (rig.empty()) continue;
    if (!rigs.count(rig)) order.push_back(rig);
    rigs[rig].push_back({JsonField(line, "file"), JsonField(line, "source")});
  }
  if (!write_dir.empty()) return WriteProfiles(data, order, rigs, write_dir);

  std::vector<RigProfile> profiles;
  if (std::filesystem::is_directory(profiles_dir)) {
    auto loaded = anyrig::LoadRigProfiles(profiles_dir);
    if (!loaded.ok()) {
      std::cerr << loaded.status().message() << "\n";
      return 1;
    }
    profiles = std::move(loaded).value();
  }
  std::printf("%-16s %4s %9s %7s %6s %-11s %-3s %-18s %-6s %-30s %9s %5s %4s %8s %7s %s\n",
              "skeleton", "J", "height", "cm", "unit", "motion_root", "up", "forward", "(src)",
              "reference", "ground", "T", "fps", "trip_err", "travel", "clip / matched profile");
  int failures = 0;
  for (const std::string& name : order) {
    std::vector<Clip> clips = rigs[name];
    if (!all) clips = {ReportClip(clips)};
    for (const Clip& clip : clips) {
      auto bvh = anyrig::ReadBvhFile(data + "/" + clip.file);
      if (!bvh.ok()) {
        std::printf("%-16s %s\n", name.c_str(), bvh.status().message().c_str());
        ++failures;
        continue;
      }
      const RigProfile* by_name = anyrig::FindRigProfileByName(profiles, name);
      const RigProfile* matched = anyrig::FindRigProfile(profiles, bvh->skeleton);
      const RigProfile profile = by_name ? *by_name : anyrig::DefaultRigProfile();
      auto rig = anyrig::MakeCanonicalRig(bvh->skeleton, bvh->motion, profile);
      if (!rig.ok()) {
        std::printf("%-16s %s: %s\n", name.c_str(), clip.file.c_str(),
                    rig.status().message().c_str());
        ++failures;
        continue;
      }
      const double ground = anyrig::EstimateGroundLevel(*rig, bvh->motion);
      const double error = RoundTripError(*rig, bvh->motion, ground);
      const Motion canonical = anyrig::ToCanonical(*rig, bvh->motion, ground);
      // Travel in the root's frame-0 facing: mocap takes start facing anywhere.
      const double heading =
          anyrig::HeadingAngle(canonical.rotation(0, 0) * Eigen::Vector3d::UnitZ());
      const Eigen::Vector3d travel = anyrig::AxisRotation(1, -heading * 180.0 / M_PI) *
                                     anyrig::EstimateGroundTravel(rig->skeleton, canonical);
      char travel_text[32] = "-";
      if (travel.norm() > 1e-3) {
        std::snprintf(travel_text, sizeof(travel_text), "%+.0fdeg",
                      std::atan2(travel.x(), travel.z()) * 180.0 / M_PI);
      }
      char cm[16] = "?";
      if (rig->cm_per_unit) std::snprintf(cm, sizeof(cm), "%.1f", rig->height * *rig->cm_per_unit);
      char unit[16] = "?";
      if (rig->cm_per_unit) std::snprintf(unit, sizeof(unit), "%.3g", *rig->cm_per_unit);
      const std::string forward = AxisName(rig->forward);
      // "pinned: quaternius/Fox__Idle.bvh frame 0" -> "pinned Fox__Idle f0".
      std::string reference = rig->reference_source;
      const std::string pinned = "pinned: ";
      if (reference.rfind(pinned, 0) == 0) {
        std::string rest = reference.substr(pinned.size());
        const size_t space = rest.find(' ');
        std::string frame = space == std::string::npos ? "" : rest.substr(space + 1);
        if (frame.rfind("frame ", 0) == 0) frame = "f" + frame.substr(6);
        reference = "pinned " + Stem(rest.substr(0, space)) + " " + frame;
      }
      if (reference.size() > 30) reference = reference.substr(0, 27) + "...";
      std::printf(
          "%-16s %4d %9.3f %7s %6s %-11s %-3s %-18s %-6s %-30s %9.3f %5d %4.0f %8.1e %7s %s%s\n",
          name.c_str(), bvh->skeleton.num_joints(), rig->height, cm, unit,
          bvh->skeleton.names[rig->motion_root].c_str(), AxisName(rig->up).c_str(), forward.c_str(),
          rig->forward_source.c_str(), reference.c_str(), ground, bvh->motion.num_frames,
          bvh->motion.fps, error, travel_text, Stem(clip.file).c_str(),
          matched ? (matched->name == name ? "" : (" [matches " + matched->name + "]").c_str())
                  : " [no profile matches]");
      if (error > 1e-9) ++failures;
      if (IsForwardLocomotion(clip.file) && travel.norm() > 1e-3 &&
          std::abs(std::atan2(travel.x(), travel.z())) > M_PI / 4) {
        std::printf("  ^ travels away from +Z\n");
      }
    }
  }
  return failures == 0 ? 0 : 1;
}
