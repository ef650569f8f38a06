#include "render/stick_figure.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <optional>

#include "skeleton/canonical.h"
#include "skeleton/kinematics.h"
#include "skeleton/rig_profile.h"

namespace anyrig::render {
namespace {

// Words of a joint name, lower case: split at non-letters and at lower-to-upper changes.
std::vector<std::string> NameWords(const std::string& name) {
  std::vector<std::string> words;
  std::string word;
  for (size_t i = 0; i < name.size(); ++i) {
    const unsigned char c = name[i];
    const bool letter = std::isalpha(c);
    const bool boundary =
        letter && std::isupper(c) && i > 0 && std::islower(static_cast<unsigned char>(name[i - 1]));
    if (!letter || boundary) {
      if (!word.empty()) words.push_back(word);
      word.clear();
    }
    if (letter) word.push_back(static_cast<char>(std::tolower(c)));
  }
  if (!word.empty()) words.push_back(word);
  return words;
}

// The rotation that takes the clip's up axis to +Y (a rotation, so handedness is kept), and
// the forward direction canonical.h found, if any.
Eigen::Quaterniond UpToY(const Skeleton& skeleton, const Motion& clip, UpAxis up,
                         std::optional<Eigen::Vector3d>* forward) {
  if (up == UpAxis::kY) return Eigen::Quaterniond::Identity();
  if (up == UpAxis::kZ) {
    return Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY());
  }
  auto rig = MakeCanonicalRig(skeleton, clip, DefaultRigProfile());
  if (!rig.ok()) return Eigen::Quaterniond::Identity();
  const Eigen::Quaterniond rotation =
      Eigen::Quaterniond::FromTwoVectors(rig->up, Eigen::Vector3d::UnitY());
  *forward = rotation * rig->forward;
  return rotation;
}

}  // namespace

Side SideFromName(const std::string& name) {
  for (const std::string& w : NameWords(name)) {
    if (w == "left" || w == "l") return Side::kLeft;
    if (w == "right" || w == "r") return Side::kRight;
  }
  return Side::kCenter;
}

std::vector<Eigen::Vector3d> StickFigure::PointsAt(double frame) const {
  frame = std::clamp(frame, 0.0, static_cast<double>(num_frames - 1));
  const int f0 = static_cast<int>(std::floor(frame));
  const int f1 = std::min(f0 + 1, num_frames - 1);
  const double w = frame - f0;
  std::vector<Eigen::Vector3d> out(num_points);
  for (int p = 0; p < num_points; ++p) out[p] = point(f0, p) * (1.0 - w) + point(f1, p) * w;
  return out;
}

Result<StickFigure> BuildStickFigure(const Skeleton& skeleton, const Motion& motion, UpAxis up,
                                     int first_frame, int end_frame) {
  const int J = skeleton.num_joints();
  if (J == 0) return Status::Error("skeleton has no joints");
  Motion clip;
  if (motion.num_frames == 0) {
    clip = Motion::RestPose(skeleton, 1, motion.fps > 0 ? motion.fps : 30.0);
  } else {
    const int end = end_frame < 0 ? motion.num_frames : std::min(end_frame, motion.num_frames);
    if (first_frame < 0 || first_frame >= end) {
      return Status::Error("frame range " + std::to_string(first_frame) + ":" +
                           (end_frame < 0 ? "" : std::to_string(end_frame)) +
                           " is empty (clip has " + std::to_string(motion.num_frames) + " frames)");
    }
    clip.fps = motion.fps;
    clip.num_joints = J;
    clip.num_frames = end - first_frame;
    clip.rotations.assign(motion.rotations.begin() + static_cast<size_t>(first_frame) * J,
                          motion.rotations.begin() + static_cast<size_t>(end) * J);
    clip.translations.assign(motion.translations.begin() + static_cast<size_t>(first_frame) * J,
                             motion.translations.begin() + static_cast<size_t>(end) * J);
  }
  const WorldMotion world = ForwardKinematics(skeleton, clip);
  std::optional<Eigen::Vector3d> canonical_forward;
  const Eigen::Quaterniond to_y_up = UpToY(skeleton, clip, up, &canonical_forward);
  const int E = static_cast<int>(skeleton.end_sites.size());
  StickFigure figure;
  figure.fps = clip.fps > 0 ? clip.fps : 30.0;
  figure.num_frames = clip.num_frames;
  figure.num_points = J + E;
  const int T = figure.num_frames, P = figure.num_points;
  figure.points.resize(static_cast<size_t>(T) * P);
  for (int t = 0; t < T; ++t) {
    for (int j = 0; j < J; ++j)
      figure.points[static_cast<size_t>(t) * P + j] = to_y_up * world.position(t, j);
    for (int e = 0; e < E; ++e)
      figure.points[static_cast<size_t>(t) * P + J + e] = to_y_up * world.end_site(t, e);
  }

  // Motion root: the first joint whose translation moves. Its static ancestors (Bandai's
  // joint_Root at the origin, a Quaternius "Root" on the floor) are not part of the body:
  // the bones leading to it are not drawn.
  double scale = 0.0;
  for (const auto& o : skeleton.offsets) scale = std::max(scale, o.norm());
  auto moves = [&](int j) {
    for (int t = 1; t < clip.num_frames; ++t) {
      if ((clip.translation(t, j) - clip.translation(0, j)).norm() > 1e-6 * std::max(scale, 1e-9)) {
        return true;
      }
    }
    return false;
  };
  int motion_root = 0;
  while (motion_root < J && !moves(motion_root)) ++motion_root;
  if (motion_root == J) motion_root = 0;  // nothing translates: an in-place clip
  // Only a pure chain above it is folded away: a first moving joint elsewhere (an animated ear
  // of an in-place clip) must not hide the body above it. A root's direct child is fine (the
  // root itself is handled below).
  for (int a = skeleton.parents[motion_root]; a > 0; a = skeleton.parents[a]) {
    if (skeleton.Children(a).size() != 1) {
      motion_root = 0;
      break;
    }
  }
  figure.root_point = motion_root;
  std::vector<bool> above_root(J, false);  // strict ancestors of the motion root
  for (int a = skeleton.parents[motion_root]; a >= 0; a = skeleton.parents[a]) above_root[a] = true;
  // A root with one child joint and no End Site is a handle of the rig, not a body part (the
  // Quaternius fox's "Body" sits on the floor under its back): its bone would be a pole.
  const bool root_has_end_site = std::any_of(skeleton.end_sites.begin(), skeleton.end_sites.end(),
                                             [](const EndSite& e) { return e.parent == 0; });
  if (J > 2 && skeleton.Children(0).size() == 1 && !root_has_end_site) above_root[0] = true;
  // A root that never moves while its children do is a handle too (the Quaternius snake's
  // "Root" on the floor, parent of Body, Tail and Mouth, each translated on its own).
  auto root_static = [&]() {
    for (int t = 1; t < clip.num_frames; ++t) {
      if ((clip.translation(t, 0) - clip.translation(0, 0)).norm() > 1e-9 * std::max(scale, 1e-9) ||
          clip.rotation(t, 0).angularDistance(clip.rotation(0, 0)) > 1e-9) {
        return false;
      }
    }
    return true;
  };
  if (skeleton.Children(0).size() > 1) {
    above_root[0] =
        J > 2 && clip.num_frames > 1 && motion_root != 0 && !root_has_end_site && root_static();
  }

  std::vector<Side> joint_side(J, Side::kCenter);
  for (int j = 0; j < J; ++j) {
    joint_side[j] = SideFromName(skeleton.names[j]);
    if (joint_side[j] == Side::kCenter && skeleton.parents[j] >= 0) {
      joint_side[j] = joint_side[skeleton.parents[j]];  // fingers of a left hand are left
    }
  }
  figure.drawn.assign(P, false);
  // A bone is drawn if it has length in some frame (zero OFFSETs make dots on dots).
  auto has_length = [&](int a, int b) {
    for (int t = 0; t < T; t += std::max(1, T / 16)) {
      if ((figure.point(t, a) - figure.point(t, b)).norm() > 1e-6 * std::max(scale, 1e-9))
        return true;
    }
    return false;
  };
  for (int j = 0; j < J; ++j) {
    const int parent = skeleton.parents[j];
    if (above_root[j]) continue;
    figure.drawn[j] = true;
    if (parent < 0 || above_root[parent] || !has_length(parent, j)) continue;
    figure.bones.emplace_back(parent, j);
    figure.bone_sides.push_back(joint_side[j]);
  }
  for (int e = 0; e < E; ++e) {
    const int parent = skeleton.end_sites[e].parent;
    if (parent < 0 || parent >= J || above_root[parent] || !has_length(parent, J + e)) continue;
    figure.bones.emplace_back(parent, J + e);
    figure.bone_sides.push_back(joint_side[parent]);
    figure.drawn[J + e] = true;
  }
  if (figure.bones.empty()) {
    // A single joint or a collapsed rig: still show every point.
    std::fill(figure.drawn.begin(), figure.drawn.end(), true);
  }

  // Floor: a low percentile of each frame's lowest point, so one glitched frame cannot sink it.
  std::vector<double> lowest(T), extent(T);
  for (int t = 0; t < T; ++t) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (int p = 0; p < P; ++p) {
      if (!figure.drawn[p]) continue;
      lo = lo.cwiseMin(figure.point(t, p));
      hi = hi.cwiseMax(figure.point(t, p));
    }
    lowest[t] = lo.y();
    extent[t] = (hi - lo).norm();
  }
  std::vector<double> sorted = lowest;
  std::sort(sorted.begin(), sorted.end());
  figure.ground = sorted[static_cast<size_t>(0.05 * (T - 1))];
  std::sort(extent.begin(), extent.end());
  figure.size = std::max(extent[T / 2], 1e-6);

  // Facing: left-to-right axis of the first frame; left = +X when facing +Z, so
  // facing = left x up. Rigs without sides face the way they travel, else +Z.
  Eigen::Vector3d left_sum = Eigen::Vector3d::Zero(), right_sum = Eigen::Vector3d::Zero();
  int left_count = 0, right_count = 0;
  for (int j = 0; j < J; ++j) {
    if (!figure.drawn[j]) continue;
    if (joint_side[j] == Side::kLeft) left_sum += figure.point(0, j), ++left_count;
    if (joint_side[j] == Side::kRight) right_sum += figure.point(0, j), ++right_count;
  }
  Eigen::Vector2d facing(0.0, 0.0);
  if (canonical_forward && std::hypot(canonical_forward->x(), canonical_forward->z()) > 0.5) {
    facing = Eigen::Vector2d(canonical_forward->x(), canonical_forward->z()) * figure.size;
  } else if (left_count > 0 && right_count > 0) {
    const Eigen::Vector3d lateral = left_sum / left_count - right_sum / right_count;
    const Eigen::Vector3d forward = lateral.cross(Eigen::Vector3d::UnitY());
    facing = Eigen::Vector2d(forward.x(), forward.z());
  }
  if (facing.norm() < 0.05 * figure.size) {
    const Eigen::Vector3d travel = figure.point(T - 1, motion_root) - figure.point(0, motion_root);
    facing = Eigen::Vector2d(travel.x(), travel.z());
  }
  if (facing.norm() < 0.05 * figure.size) facing = Eigen::Vector2d(0.0, 1.0);
  figure.facing = facing.normalized();
  return figure;
}

}  // namespace anyrig::render
