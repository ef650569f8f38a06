#include "skeleton/canonical.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <stdexcept>
#include <tuple>

#include "skeleton/kinematics.h"

namespace anyrig {
namespace {

// ---- Motion root -------------------------------------------------------------------------

bool SameRotation(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return std::min((a.coeffs() - b.coeffs()).norm(), (a.coeffs() + b.coeffs()).norm()) <= 1e-12;
}

bool IsStatic(const Motion& motion, int joint) {
  for (int t = 1; t < motion.num_frames; ++t) {
    const Eigen::Vector3d& p0 = motion.translation(0, joint);
    if ((motion.translation(t, joint) - p0).norm() > 1e-9 * (1.0 + p0.norm())) return false;
    if (!SameRotation(motion.rotation(t, joint), motion.rotation(0, joint))) return false;
  }
  return true;
}

// Largest offset length: the scale for "translation moves" tolerances.
double OffsetScale(const Skeleton& skeleton) {
  double scale = 1e-12;
  for (const auto& o : skeleton.offsets) scale = std::max(scale, o.norm());
  for (const auto& e : skeleton.end_sites) scale = std::max(scale, e.offset.norm());
  return scale;
}

bool TranslationMoves(const Motion& motion, int joint, double tolerance) {
  for (int t = 1; t < motion.num_frames; ++t) {
    if ((motion.translation(t, joint) - motion.translation(0, joint)).norm() > tolerance)
      return true;
  }
  return false;
}

bool HasEndSite(const Skeleton& skeleton, int joint) {
  for (const EndSite& e : skeleton.end_sites) {
    if (e.parent == joint) return true;
  }
  return false;
}

// Why `joint` cannot be folded into its only child, or "" when it can.
std::string FoldBlocker(const Skeleton& skeleton, const Motion& motion, int joint) {
  if (skeleton.Children(joint).size() != 1) return "has several children";
  if (HasEndSite(skeleton, joint)) return "has an End Site";
  if (!IsStatic(motion, joint)) return "moves in this motion";
  return "";
}

// ---- Names --------------------------------------------------------------------------------

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool ContainsAny(const std::string& lower_name, std::initializer_list<const char*> words) {
  for (const char* w : words) {
    if (lower_name.find(w) != std::string::npos) return true;
  }
  return false;
}

bool IsLegName(const std::string& name) {
  return ContainsAny(Lower(name), {"leg", "foot", "toe", "thigh", "knee", "shin", "calf", "ankle"});
}

bool IsHeadName(const std::string& name) {
  return ContainsAny(Lower(name),
                     {"head", "face", "mouth", "jaw", "nose", "snout", "beak", "neck"});
}

bool IsTailName(const std::string& name) { return ContainsAny(Lower(name), {"tail", "sting"}); }

// ---- Geometry of one pose -----------------------------------------------------------------

// Points of a pose: joints [J] then End Sites [E], source world frame.
struct PoseGeometry {
  const Skeleton* skeleton = nullptr;
  std::vector<Eigen::Vector3d> points;
  int motion_root = 0;

  const Eigen::Vector3d& joint(int j) const { return points[j]; }
  // True for the points that belong to the canonical part (motion root and below).
  bool InCanonicalPart(int point) const {
    const int n = skeleton->num_joints();
    const int owner = point < n ? point : skeleton->end_sites[point - n].parent;
    return owner >= motion_root;
  }
};

double Extent(const PoseGeometry& g) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (size_t i = 0; i < g.points.size(); ++i) {
    if (!g.InCanonicalPart(static_cast<int>(i))) continue;
    lo = lo.cwiseMin(g.points[i]);
    hi = hi.cwiseMax(g.points[i]);
  }
  return (hi - lo).maxCoeff();
}

// Sum of left - right over the shallowest side pairs that are apart: the first level of the
// side chains (hips, shoulders, the first bone of a leg or fin) where the two joints do not
// coincide (CMU's LHipJoint and RHipJoint do). Trunk joints do not swing like hands and feet,
// and childless pairs (IK foot targets, which step apart) count only when nothing else does.
Eigen::Vector3d LeftVector(const PoseGeometry& g, const std::vector<std::pair<int, int>>& pairs,
                           double* total_length) {
  const Skeleton& s = *g.skeleton;
  std::vector<int> side_depth(s.num_joints(), -1);
  for (const auto& [l, r] : pairs) side_depth[l] = side_depth[r] = 0;
  for (int j = 0; j < s.num_joints(); ++j) {
    const int p = s.parents[j];
    if (side_depth[j] >= 0 && p >= 0 && side_depth[p] >= 0) side_depth[j] = side_depth[p] + 1;
  }
  std::vector<std::pair<int, int>> candidates;
  for (const auto& [l, r] : pairs) {
    if (!s.Children(l).empty() && !s.Children(r).empty()) candidates.emplace_back(l, r);
  }
  if (candidates.empty()) candidates = pairs;
  const double min_separation = 0.02 * Extent(g);
  std::vector<std::pair<int, int>> chosen;
  for (int level = 0; chosen.empty() && level < s.num_joints(); ++level) {
    for (const auto& [l, r] : candidates) {
      if (std::max(side_depth[l], side_depth[r]) == level &&
          (g.joint(l) - g.joint(r)).norm() >= min_separation) {
        chosen.emplace_back(l, r);
      }
    }
  }
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  *total_length = 0;
  for (const auto& [l, r] : chosen) {
    const Eigen::Vector3d d = g.joint(l) - g.joint(r);
    sum += d;
    *total_length += d.norm();
  }
  return sum;
}

// Up from the legs: the signed axis (perpendicular to `left` when known) opposite to where the
// leg tips lie as seen from the motion root. Empty when the rig has no legs or they do not
// point clearly along one axis.
std::optional<Eigen::Vector3d> UpFromLegs(const PoseGeometry& g,
                                          const std::vector<std::pair<int, int>>& pairs,
                                          const Eigen::Vector3d& left_unit) {
  const Skeleton& s = *g.skeleton;
  std::vector<bool> sided(s.num_joints(), false);
  for (const auto& [l, r] : pairs) sided[l] = sided[r] = true;
  // Each leg tip as seen from the top of its chain (the highest side-named ancestor): the
  // motion root is no reference, Quaternius puts it at ground level below the legs.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int count = 0;
  for (int j = g.motion_root; j < s.num_joints(); ++j) {
    if (!sided[j] || !IsLegName(s.names[j])) continue;
    bool has_leg_child = false;
    for (int c : s.Children(j)) has_leg_child |= IsLegName(s.names[c]);
    if (has_leg_child) continue;
    int top = j;
    while (s.parents[top] >= g.motion_root && sided[s.parents[top]]) top = s.parents[top];
    if (top == j) continue;  // a lone IK target, no chain
    Eigen::Vector3d tip = g.joint(j);
    for (size_t e = 0; e < s.end_sites.size(); ++e) {
      if (s.end_sites[e].parent == j) tip = g.points[s.num_joints() + e];
    }
    sum += tip - g.joint(top);
    ++count;
  }
  if (count == 0) return std::nullopt;
  if (left_unit.squaredNorm() > 0) sum -= sum.dot(left_unit) * left_unit;
  const double extent = Extent(g);
  if (sum.norm() / count < 0.05 * extent) return std::nullopt;
  const Eigen::Vector3d down = sum.normalized();
  int best = -1;
  double best_cos = 0;
  for (int a = 0; a < 3; ++a) {
    if (left_unit.squaredNorm() > 0 && std::abs(left_unit[a]) > 0.7) continue;
    if (std::abs(down[a]) > std::abs(best_cos)) {
      best = a;
      best_cos = down[a];
    }
  }
  if (best < 0 || std::abs(best_cos) < 0.7) return std::nullopt;
  return Eigen::Vector3d(-(best_cos > 0 ? 1.0 : -1.0) * Eigen::Vector3d::Unit(best));
}

Eigen::Vector3d Horizontal(const Eigen::Vector3d& v, const Eigen::Vector3d& up) {
  return v - v.dot(up) * up;
}

struct Axes {
  Eigen::Vector3d up = Eigen::Vector3d::UnitY(), forward = Eigen::Vector3d::UnitZ();
  std::string up_source, forward_source;
};

Axes DetectAxes(const PoseGeometry& g, const RigProfile& profile) {
  const Skeleton& s = *g.skeleton;
  std::vector<std::pair<int, int>> pairs;
  for (const auto& pair : FindSidePairs(s)) {
    if (pair.first >= g.motion_root && pair.second >= g.motion_root) pairs.push_back(pair);
  }
  double pair_length = 0;
  const Eigen::Vector3d left = LeftVector(g, pairs, &pair_length);
  // Pairs must agree on a side direction to count (a lying-down spread of limbs can cancel).
  const bool left_known = pair_length > 0 && left.norm() > 0.2 * pair_length;
  Axes axes;
  if (profile.up) {
    axes.up = *profile.up;
    axes.up_source = "profile";
  } else if (auto up = UpFromLegs(
                 g, pairs,
                 left_known ? Eigen::Vector3d(left.normalized()) : Eigen::Vector3d::Zero())) {
    axes.up = *up;
    axes.up_source = "legs";
  } else {
    axes.up = Eigen::Vector3d::UnitY();
    axes.up_source = "default";
  }
  const Eigen::Vector3d up = axes.up;
  std::optional<Eigen::Vector3d> forward;
  if (profile.forward && Horizontal(*profile.forward, up).norm() > 1e-6) {
    forward = Horizontal(*profile.forward, up);
    axes.forward_source = "profile";
  }
  if (!forward && left_known) {
    const Eigen::Vector3d left_h = Horizontal(left, up);
    if (left_h.norm() > 0.2 * pair_length) {
      forward = left_h.normalized().cross(up);
      axes.forward_source = "sides";
    }
  }
  if (!forward) {
    Eigen::Vector3d head = Eigen::Vector3d::Zero(), tail = Eigen::Vector3d::Zero();
    int heads = 0, tails = 0;
    for (int j = g.motion_root; j < s.num_joints(); ++j) {
      if (IsHeadName(s.names[j])) {
        head += g.joint(j);
        ++heads;
      } else if (IsTailName(s.names[j])) {
        tail += g.joint(j);
        ++tails;
      }
    }
    if (heads > 0) {
      const Eigen::Vector3d back =
          tails > 0 ? Eigen::Vector3d(tail / tails) : g.joint(g.motion_root);
      const Eigen::Vector3d d = Horizontal(head / heads - back, up);
      if (d.norm() > 1e-6 * Extent(g)) {
        forward = d;
        axes.forward_source = "head-tail";
      }
    }
  }
  if (!forward || forward->norm() < 1e-12) {
    forward = Horizontal(Eigen::Vector3d::UnitZ(), up);
    if (forward->norm() < 0.5) forward = Horizontal(Eigen::Vector3d::UnitY(), up);
    axes.forward_source = "default";
  }
  axes.forward = forward->normalized();
  return axes;
}

PoseGeometry Geometry(const Skeleton& skeleton, const Pose& pose, int motion_root) {
  PoseGeometry g;
  g.skeleton = &skeleton;
  g.points = PosePoints(skeleton, pose);
  g.motion_root = motion_root;
  return g;
}

bool PlausibleRest(const Skeleton& skeleton, const Motion& motion, int motion_root) {
  const PoseGeometry rest = Geometry(skeleton, RestPose(skeleton), motion_root);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (size_t i = 0; i < rest.points.size(); ++i) {
    if (!rest.InCanonicalPart(static_cast<int>(i))) continue;
    lo = lo.cwiseMin(rest.points[i]);
    hi = hi.cwiseMax(rest.points[i]);
  }
  Eigen::Vector3d extent = hi - lo;
  std::sort(extent.data(), extent.data() + 3);
  if (extent[2] <= 0 || extent[1] < 0.2 * extent[2]) return false;
  // Bones that nearly all lie along one axis line (Bandai and ACCAD along X, Quaternius and
  // CC3 along Y) are an export convention, not a pose; a real pose mixes directions.
  Eigen::Vector3d along = Eigen::Vector3d::Zero();
  double total = 0;
  auto add_bone = [&](const Eigen::Vector3d& offset) {
    const double length = offset.norm();
    total += length;
    for (int a = 0; a < 3; ++a) {
      if (std::abs(offset[a]) >= 0.95 * length) along[a] += length;
    }
  };
  for (int j = motion_root + 1; j < skeleton.num_joints(); ++j) add_bone(skeleton.offsets[j]);
  for (const EndSite& e : skeleton.end_sites) {
    if (e.parent >= motion_root) add_bone(e.offset);
  }
  if (total > 0 && along.maxCoeff() >= 0.75 * total) return false;
  const RigProfile none;
  const auto pairs = FindSidePairs(skeleton);
  bool has_legs = false;
  for (const auto& [l, r] : pairs) has_legs |= IsLegName(skeleton.names[l]);
  if (!has_legs) {
    // No legs to say which way is down: a rest pose far taller than a real frame stands on
    // its tail (Quaternius fish and snakes).
    if (motion.num_frames == 0) return true;
    const PoseGeometry frame = Geometry(skeleton, PoseAtFrame(motion, 0), motion_root);
    double rest_lo = 1e300, rest_hi = -1e300, frame_lo = 1e300, frame_hi = -1e300;
    for (size_t i = 0; i < rest.points.size(); ++i) {
      if (!rest.InCanonicalPart(static_cast<int>(i))) continue;
      rest_lo = std::min(rest_lo, rest.points[i].y());
      rest_hi = std::max(rest_hi, rest.points[i].y());
      frame_lo = std::min(frame_lo, frame.points[i].y());
      frame_hi = std::max(frame_hi, frame.points[i].y());
    }
    return rest_hi - rest_lo <= 1.5 * (frame_hi - frame_lo);
  }
  const Axes rest_axes = DetectAxes(rest, none);
  // Legs that point up (Quaternius bones all along +Y) mean a collapsed pose: nobody authors
  // a rig upside down.
  if (rest_axes.up_source != "legs") return false;
  if (!rest_axes.up.isApprox(Eigen::Vector3d::UnitY()) &&
      !rest_axes.up.isApprox(Eigen::Vector3d::UnitZ())) {
    return false;
  }
  if (motion.num_frames == 0) return true;
  const PoseGeometry frame = Geometry(skeleton, PoseAtFrame(motion, 0), motion_root);
  const Axes frame_axes = DetectAxes(frame, none);
  if (frame_axes.up_source == "legs" && frame_axes.up.dot(rest_axes.up) < 0.99) return false;
  // A rest pose clearly shorter than a real frame is folded up (ACCAD's zero pose crouches).
  auto vertical = [&](const PoseGeometry& pose) {
    double lo = 1e300, hi = -1e300;
    for (size_t i = 0; i < pose.points.size(); ++i) {
      if (!pose.InCanonicalPart(static_cast<int>(i))) continue;
      lo = std::min(lo, rest_axes.up.dot(pose.points[i]));
      hi = std::max(hi, rest_axes.up.dot(pose.points[i]));
    }
    return hi - lo;
  };
  return vertical(rest) >= 0.85 * vertical(frame);
}

Eigen::Quaterniond Conjugated(const Eigen::Quaterniond& c, const Eigen::Quaterniond& q) {
  return (c * q * c.conjugate()).normalized();
}

// ---- Standing reference pose ----------------------------------------------------------

// 0 at or below `full` degrees, 1 at or above `none`, smooth between: how much a bone is NOT
// straightened, so a rule has no jump where a clip's mean crosses a threshold.
double Keep(double angle_deg, double full, double none) {
  if (angle_deg <= full) return 0;
  if (angle_deg >= none) return 1;
  const double x = (angle_deg - full) / (none - full);
  return x * x * (3 - 2 * x);
}

// Signed rotation about `up` from horizontal `from` to horizontal `to`.
Eigen::Quaterniond TurnAbout(const Eigen::Vector3d& up, const Eigen::Vector3d& from,
                             const Eigen::Vector3d& to) {
  const double angle = std::atan2(from.cross(to).dot(up), from.dot(to));
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, up));
}

PoseGeometry FrameGeometry(const Skeleton& s, const WorldMotion& world, int t, int motion_root) {
  PoseGeometry g;
  g.skeleton = &s;
  g.motion_root = motion_root;
  g.points.reserve(s.num_joints() + s.end_sites.size());
  for (int j = 0; j < s.num_joints(); ++j) g.points.push_back(world.position(t, j));
  for (int e = 0; e < world.num_end_sites; ++e) g.points.push_back(world.end_site(t, e));
  return g;
}

// Up of a clip in a file of either convention, Y up or Z up (nobody authors a rig upside down
// or on its side). First the ground: the body touches it in nearly every frame, so the lowest
// point along up stays level while along a horizontal axis it moves as the body travels, falls
// or swings (a death clip that ends lying down, which fools the legs, keeps its ground). When
// the ground does not tell, the legs vote frame by frame; then the flatter extent; then +Y.
Eigen::Vector3d DetectUpOfMotion(const Skeleton& s, const WorldMotion& world, int m,
                                 std::string* source) {
  const int frames = world.num_frames;
  const Eigen::Vector3d candidates[2] = {Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()};
  double sum[2] = {0, 0}, sum2[2] = {0, 0}, spread[2], size = 0;
  int votes[2] = {0, 0};
  const RigProfile none;
  for (int t = 0; t < frames; ++t) {
    const PoseGeometry g = FrameGeometry(s, world, t, m);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (size_t i = 0; i < g.points.size(); ++i) {
      if (!g.InCanonicalPart(static_cast<int>(i))) continue;
      lo = lo.cwiseMin(g.points[i]);
      hi = hi.cwiseMax(g.points[i]);
    }
    size += (hi - lo).norm();
    for (int c = 0; c < 2; ++c) {
      const double low = lo[c + 1];  // candidates are +Y and +Z
      sum[c] += low;
      sum2[c] += low * low;
    }
    const Axes axes = DetectAxes(g, none);
    if (axes.up_source == "legs") {
      for (int k = 0; k < 2; ++k) votes[k] += axes.up.isApprox(candidates[k]) ? 1 : 0;
    }
  }
  for (int c = 0; c < 2; ++c) {
    const double mean = sum[c] / frames;
    spread[c] = std::sqrt(std::max(0.0, sum2[c] / frames - mean * mean));
  }
  size /= frames;
  // The ground tells when one axis keeps it level (within 2% of the body's size) and the
  // other moves at least three times as much; the legs tell by a two-thirds majority of the
  // frames that show them. Where both tell and disagree (a flier's ground, a lying body's
  // legs), or neither does, +Y, the more common convention.
  int ground = -1, legs = -1;
  for (int c = 0; c < 2; ++c) {
    const double other = spread[1 - c];
    if (spread[c] < 0.02 * size && other > 3 * spread[c] && other > 0.02 * size) ground = c;
  }
  const int voted = votes[0] + votes[1];
  for (int c = 0; c < 2; ++c) {
    if (voted > 0 && 3 * votes[c] >= 2 * voted) legs = c;
  }
  if (ground >= 0 && (legs < 0 || legs == ground)) {
    *source = legs == ground ? "ground and legs" : "ground";
    return candidates[ground];
  }
  if (legs >= 0 && ground < 0) {
    *source = "legs";
    return candidates[legs];
  }
  *source = ground >= 0 ? "default (ground and legs disagree)" : "default";
  return candidates[0];
}

}  // namespace

StandingPose DeriveStandingPose(const Skeleton& s, const Motion& motion, int m,
                                const std::optional<Eigen::Vector3d>& known_up) {
  const int n = s.num_joints();
  // Up to 120 evenly spaced frames: the pose is a mean, a clip's length adds nothing to it.
  Motion sampled = motion.num_frames > 0 ? Motion() : Motion::RestPose(s, 1, 30);
  if (motion.num_frames > 0) {
    const int count = std::min(motion.num_frames, 120);
    sampled.fps = motion.fps;
    sampled.num_frames = count;
    sampled.num_joints = n;
    for (int k = 0; k < count; ++k) {
      const int t = count == 1 ? 0
                               : static_cast<int>((static_cast<long long>(k) * (motion.num_frames - 1)) /
                                                  (count - 1));
      for (int j = 0; j < n; ++j) {
        sampled.rotations.push_back(motion.rotation(t, j));
        sampled.translations.push_back(motion.translation(t, j));
      }
    }
  }
  const WorldMotion world = ForwardKinematics(s, sampled);
  const int frames = world.num_frames;
  StandingPose out;

  // Up: the axis the legs point away from, by a vote over the frames (a frame or two of a
  // crawl or a fall does not turn the world).
  RigProfile none;
  if (known_up) {
    out.up = known_up->normalized();
    out.up_source = "profile";
  } else {
    out.up = DetectUpOfMotion(s, world, m, &out.up_source);
  }
  const Eigen::Vector3d up = out.up;
  RigProfile with_up;
  with_up.up = up;
  const Eigen::Vector3d forward = DetectAxes(FrameGeometry(s, world, 0, m), with_up).forward;

  // Each frame turned about up so that the motion root faces as in frame 0: the root-local
  // direction that pointed forward in frame 0, followed through the clip.
  const Eigen::Vector3d root_local = world.rotation(0, m).conjugate() * forward;
  std::vector<Eigen::Quaterniond> heading(frames, Eigen::Quaterniond::Identity());
  for (int t = 1; t < frames; ++t) {
    const Eigen::Vector3d h = Horizontal(world.rotation(t, m) * root_local, up);
    heading[t] = h.norm() < 0.3 ? heading[t - 1] : TurnAbout(up, h.normalized(), forward);
  }

  // Mean world rotation of each joint over the heading-aligned frames (the chordal mean:
  // quaternions on one hemisphere, summed, normalised). A rest-pose change multiplies every
  // frame's world rotation on the right by one rotation, and so the mean: the mean pose's
  // positions do not depend on the rest pose.
  std::vector<Eigen::Quaterniond> mean(n);
  for (int j = 0; j < n; ++j) {
    if (j < m) {
      mean[j] = world.rotation(0, j);
      continue;
    }
    Eigen::Vector4d sum = Eigen::Vector4d::Zero();
    const Eigen::Quaterniond first = heading[0] * world.rotation(0, j);
    for (int t = 0; t < frames; ++t) {
      Eigen::Quaterniond q = heading[t] * world.rotation(t, j);
      if (q.coeffs().dot(first.coeffs()) < 0) q.coeffs() = -q.coeffs();
      sum += q.coeffs();
    }
    mean[j] = Eigen::Quaterniond(sum.normalized());
    if (!(sum.norm() > 1e-9)) mean[j] = first;
  }

  // Limbs hang: a bone of a side chain below its first joint (upper arm, forearm, hand, thigh,
  // shin, the segments of a spider's leg), whose mean points down or out to the side, is turned
  // straight down, keeping its twist. The first bone of a chain (clavicle, hip) keeps its mean
  // so the rig keeps its width. Bones pointing forward (feet) keep theirs unless nearly down.
  std::vector<int> side_depth(n, -1);
  for (const auto& [l, r] : FindSidePairs(s)) side_depth[l] = side_depth[r] = 0;
  for (int j = 0; j < n; ++j) {
    const int p = s.parents[j];
    if (side_depth[j] >= 0 && p >= 0 && side_depth[p] >= 0) side_depth[j] = side_depth[p] + 1;
  }
  const Eigen::Vector3d left = up.cross(forward).normalized();
  std::vector<Eigen::Quaterniond> reference = mean;
  int straightened = 0;
  for (int j = m; j < n; ++j) {
    if (side_depth[j] < 1) continue;
    const std::vector<int> children = s.Children(j);
    Eigen::Vector3d bone = Eigen::Vector3d::Zero();
    int sites = 0;
    for (const EndSite& e : s.end_sites) {
      if (e.parent == j) {
        bone = e.offset;
        ++sites;
      }
    }
    if (children.size() + sites != 1) continue;
    if (children.size() == 1) bone = s.offsets[children[0]];
    if (children.size() == 1 && s.HasPositionChannels(children[0])) {
      // Bandai's position channels hold the OFFSET; the frames' mean is what the bone is.
      Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
      for (int t = 0; t < frames; ++t) t_sum += sampled.translation(t, children[0]);
      bone = t_sum / frames;
    }
    if (!(bone.norm() > 0)) continue;
    const Eigen::Vector3d b = (mean[j] * bone).normalized();
    const double angle = std::acos(std::clamp(-b.dot(up), -1.0, 1.0)) * 180 / M_PI;
    const bool sideways = std::abs(b.dot(left)) >= std::abs(b.dot(forward));
    const double keep = sideways ? Keep(angle, 100, 130) : Keep(angle, 45, 70);
    if (keep >= 1) continue;
    const Eigen::Quaterniond down = Eigen::Quaterniond::FromTwoVectors(b, -up);
    reference[j] = (Eigen::Quaterniond::Identity().slerp(1 - keep, down) * mean[j]).normalized();
    ++straightened;
  }

  // Local rotations from the world ones; translations: the frames' mean (the root's: frame 0).
  out.pose = RestPose(s);
  for (int j = 0; j < n; ++j) {
    const int p = s.parents[j];
    out.pose.rotations[j] =
        (p < 0 ? reference[j] : reference[p].conjugate() * reference[j]).normalized();
    if (j <= m) {
      out.pose.translations[j] = sampled.translation(0, j);
      continue;
    }
    Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
    for (int t = 0; t < frames; ++t) t_sum += sampled.translation(t, j);
    out.pose.translations[j] = t_sum / frames;
  }
  out.note = "standing, from " + std::to_string(frames) + (frames == 1 ? " frame" : " frames") +
             (motion.num_frames == 0 ? " (rest pose)" : "") + ", " + std::to_string(straightened) +
             " limb bones straightened";
  return out;
}


Result<int> FindMotionRoot(const Skeleton& skeleton, const Motion& motion,
                           const std::string& pinned_name) {
  if (motion.num_frames > 0 && motion.num_joints != skeleton.num_joints()) {
    return Status::Error("motion has " + std::to_string(motion.num_joints) +
                         " joints, the skeleton " + std::to_string(skeleton.num_joints()));
  }
  if (!pinned_name.empty()) {
    const int m = skeleton.Find(pinned_name);
    if (m < 0) return Status::Error("motion_root '" + pinned_name + "' is not a joint of the rig");
    // A pinned root with position channels can absorb ancestors that move (Bandai's run
    // clips translate joint_Root): world positions stay exact, the ancestors come back still.
    const bool absorbs = skeleton.HasPositionChannels(m);
    for (int a = skeleton.parents[m]; a >= 0; a = skeleton.parents[a]) {
      std::string why = FoldBlocker(skeleton, motion, a);
      if (absorbs && why == "moves in this motion") why.clear();
      if (!why.empty()) {
        return Status::Error("motion_root '" + pinned_name + "': its ancestor '" +
                             skeleton.names[a] + "' " + why + ", so it cannot be folded");
      }
    }
    return m;
  }
  const double tolerance = 1e-6 * OffsetScale(skeleton);
  int j = 0;
  while (true) {
    if (TranslationMoves(motion, j, tolerance)) return j;
    if (!FoldBlocker(skeleton, motion, j).empty()) return 0;
    j = skeleton.Children(j)[0];
  }
}

std::vector<std::pair<int, int>> FindSidePairs(const Skeleton& skeleton) {
  // Candidate (priority, key) -> joints on each side. The key is the name with the side token
  // replaced by '\x01'; lower priority numbers are tried first.
  std::map<std::pair<int, std::string>, std::pair<std::vector<int>, std::vector<int>>> groups;
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const std::string& name = skeleton.names[j];
    const std::string lower = Lower(name);
    for (const auto& [word, is_left] :
         {std::pair<const char*, bool>{"left", true}, {"right", false}}) {
      const size_t len = std::string(word).size();
      for (size_t i = lower.find(word); i != std::string::npos; i = lower.find(word, i + 1)) {
        const std::string key = name.substr(0, i) + '\x01' + name.substr(i + len);
        auto& group = groups[{0, key}];
        (is_left ? group.first : group.second).push_back(j);
      }
    }
    const int n = static_cast<int>(name.size());
    for (int i = 0; i < n; ++i) {
      const char c = name[i];
      const bool is_left = c == 'L' || c == 'l';
      if (!is_left && c != 'R' && c != 'r') continue;
      const bool upper = std::isupper(static_cast<unsigned char>(c));
      auto alnum = [&](int k) { return std::isalnum(static_cast<unsigned char>(name[k])) != 0; };
      auto is_upper = [&](int k) { return std::isupper(static_cast<unsigned char>(name[k])) != 0; };
      auto is_lower = [&](int k) { return std::islower(static_cast<unsigned char>(name[k])) != 0; };
      const bool starts = i == 0 || !alnum(i - 1) || (upper && is_lower(i - 1));
      const bool ends = i == n - 1 || !alnum(i + 1) || is_upper(i + 1) || i == 0;
      if (!starts || !ends) continue;
      // Suffix and separated tokens first (Hand_L), then camel-case and prefixes (LThumb, lhand).
      const int priority = (i == n - 1 || !alnum(i + 1)) ? 1 : 2;
      const std::string key = name.substr(0, i) + '\x01' + name.substr(i + 1);
      auto& group = groups[{priority, key}];
      (is_left ? group.first : group.second).push_back(j);
    }
  }
  std::vector<std::pair<int, int>> pairs;
  std::vector<bool> used(skeleton.num_joints(), false);
  for (const auto& [key, sides] : groups) {
    if (sides.first.size() != 1 || sides.second.size() != 1) continue;
    const int l = sides.first[0], r = sides.second[0];
    if (l == r || used[l] || used[r]) continue;
    used[l] = used[r] = true;
    pairs.emplace_back(l, r);
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

bool IsPlausibleRestPose(const Skeleton& skeleton, const Motion& motion) {
  Result<int> m = FindMotionRoot(skeleton, motion);
  return PlausibleRest(skeleton, motion, m.ok() ? *m : 0);
}

Result<CanonicalRig> MakeCanonicalRig(const Skeleton& source, const Motion& motion,
                                      const RigProfile& profile) {
  Status valid = source.Validate();
  if (!valid.ok()) return valid;
  Result<int> motion_root = FindMotionRoot(source, motion, profile.motion_root);
  if (!motion_root.ok()) return motion_root.status();
  const int m = *motion_root;
  const int n = source.num_joints();

  CanonicalRig rig;
  rig.profile_name = profile.name;
  rig.source = source;
  rig.motion_root = m;
  rig.cm_per_unit = profile.cm_per_unit;
  const Pose constant = motion.num_frames > 0 ? PoseAtFrame(motion, 0) : RestPose(source);
  rig.folded_rotations.assign(constant.rotations.begin(), constant.rotations.begin() + m);
  rig.folded_translations.assign(constant.translations.begin(), constant.translations.begin() + m);

  // Reference pose.
  const ReferencePoseSpec& spec = profile.reference_pose;
  std::optional<Eigen::Vector3d> standing_up;  // the up a standing pose was derived with
  std::string standing_up_source;
  switch (spec.kind) {
    case ReferencePoseKind::kAuto:
      if (motion.num_frames == 0 || PlausibleRest(source, motion, m)) {
        rig.reference = RestPose(source);
        rig.reference_source = "rest";
      } else {
        rig.reference = PoseAtFrame(motion, 0);
        rig.reference_source = "frame 0";
      }
      break;
    case ReferencePoseKind::kRest:
      rig.reference = RestPose(source);
      rig.reference_source = "rest";
      break;
    case ReferencePoseKind::kStanding: {
      StandingPose standing = DeriveStandingPose(source, motion, m, profile.up);
      rig.reference = std::move(standing.pose);
      rig.reference_source = standing.note;
      standing_up = standing.up;
      standing_up_source = standing.up_source;
      break;
    }
    case ReferencePoseKind::kFrame:
    case ReferencePoseKind::kPinned: {
      Result<Pose> pose = ResolvePinnedOrFramePose(spec, source, motion, &rig.warnings);
      if (!pose.ok()) {
        return pose.status().WithPrefix(profile.file.empty() ? profile.name : profile.file);
      }
      rig.reference = std::move(pose).value();
      rig.reference_source = spec.kind == ReferencePoseKind::kFrame
                                 ? "frame " + std::to_string(spec.frame)
                                 : "pinned" + (spec.note.empty() ? "" : ": " + spec.note);
      break;
    }
  }
  Result<RebasedRig> rebased = RebasedRig::Create(source, rig.reference);
  if (!rebased.ok()) return rebased.status();
  rig.reference_world = rebased->reference_world_rotations();

  // Axes and the rotation C (rows: left, up, forward).
  const PoseGeometry geometry = Geometry(source, rig.reference, m);
  RigProfile axes_profile = profile;
  if (standing_up) axes_profile.up = standing_up;
  const Axes axes = DetectAxes(geometry, axes_profile);
  rig.up = axes.up.normalized();
  rig.forward = axes.forward;
  rig.left = rig.up.cross(rig.forward).normalized();
  rig.up_source = standing_up ? standing_up_source : axes.up_source;
  rig.forward_source = axes.forward_source;
  rig.source_to_canonical.row(0) = rig.left.transpose();
  rig.source_to_canonical.row(1) = rig.up.transpose();
  rig.source_to_canonical.row(2) = rig.forward.transpose();

  double lo = 1e300, hi = -1e300;
  for (size_t i = 0; i < geometry.points.size(); ++i) {
    if (!geometry.InCanonicalPart(static_cast<int>(i))) continue;
    const double y = rig.up.dot(geometry.points[i]);
    lo = std::min(lo, y);
    hi = std::max(hi, y);
  }
  rig.measured_height = hi - lo;
  if (!(rig.measured_height > 1e-9 * OffsetScale(source))) {
    return Status::Error("the reference pose of rig '" + profile.name +
                         "' has no vertical extent (height " + std::to_string(rig.measured_height) +
                         ")");
  }
  rig.height = profile.height ? *profile.height : rig.measured_height;
  if ((standing_up || spec.derived_standing) && !profile.height) {
    // A body that lies flat (a fish on its side, an anglerfish, a snake) measures by a quarter
    // of its length or width where that is more than its height: its features stay within the
    // range of the rest instead of hundreds of deviations out.
    double length = 0;
    for (const Eigen::Vector3d& axis : {rig.left, rig.forward}) {
      double a = 1e300, b = -1e300;
      for (size_t i = 0; i < geometry.points.size(); ++i) {
        if (!geometry.InCanonicalPart(static_cast<int>(i))) continue;
        a = std::min(a, axis.dot(geometry.points[i]));
        b = std::max(b, axis.dot(geometry.points[i]));
      }
      length = std::max(length, b - a);
    }
    rig.height = std::max(rig.height, 0.25 * length);
  }

  // Which translations are animated: position channels whose values leave the OFFSET.
  rig.animated_translation.assign(n, false);
  const double tolerance = 1e-6 * rig.height;
  for (int j = m; j < n; ++j) {
    if (j == m || !source.HasPositionChannels(j)) {
      rig.animated_translation[j] = j == m;
      continue;
    }
    bool moves = motion.num_frames == 0;
    for (int t = 0; t < motion.num_frames && !moves; ++t) {
      moves = (motion.translation(t, j) - source.offsets[j]).norm() > tolerance;
    }
    rig.animated_translation[j] = moves;
  }

  // Canonical skeleton: the re-based offsets rotated by C and divided by the height.
  const Eigen::Matrix3d& c = rig.source_to_canonical;
  const Skeleton& based = rebased->rebased();
  Skeleton& out = rig.skeleton;
  for (int j = m; j < n; ++j) {
    out.names.push_back(source.names[j]);
    out.parents.push_back(j == m ? -1 : source.parents[j] - m);
    if (j == m) {
      out.offsets.push_back(
          Eigen::Vector3d(0, (rig.up.dot(geometry.joint(m)) - lo) / rig.height, 0));
    } else {
      out.offsets.push_back(c * based.offsets[j] / rig.height);
    }
    std::vector<Channel> channels;
    if (rig.animated_translation[j]) {
      channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition};
    }
    int rotations = 0;
    for (Channel ch : source.channels[j]) {
      if (!IsPositionChannel(ch)) {
        channels.push_back(ch);
        ++rotations;
      }
    }
    if (rotations != 3) {
      channels.erase(channels.end() - rotations, channels.end());
      channels.insert(channels.end(),
                      {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation});
    }
    out.channels.push_back(channels);
  }
  for (size_t e = 0; e < source.end_sites.size(); ++e) {
    if (source.end_sites[e].parent < m) continue;
    EndSite site;
    site.parent = source.end_sites[e].parent - m;
    site.offset = c * based.end_sites[e].offset / rig.height;
    out.end_sites.push_back(site);
  }
  Status canonical_valid = out.Validate();
  if (!canonical_valid.ok()) return canonical_valid.WithPrefix("canonical rig");
  return rig;
}

double EstimateGroundLevel(const CanonicalRig& rig, const Motion& source_motion) {
  const Skeleton& s = rig.source;
  const int m = rig.motion_root;
  std::vector<double> lows;
  auto lowest = [&](const std::vector<Eigen::Vector3d>& joints,
                    const std::vector<Eigen::Vector3d>& sites) {
    double low = 1e300;
    for (int j = m; j < s.num_joints(); ++j) low = std::min(low, rig.up.dot(joints[j]));
    for (size_t e = 0; e < s.end_sites.size(); ++e) {
      if (s.end_sites[e].parent >= m) low = std::min(low, rig.up.dot(sites[e]));
    }
    return low;
  };
  if (source_motion.num_frames == 0) {
    std::vector<Eigen::Vector3d> points = PosePoints(s, rig.reference);
    std::vector<Eigen::Vector3d> sites(points.begin() + s.num_joints(), points.end());
    points.resize(s.num_joints());
    return lowest(points, sites);
  }
  const WorldMotion world = ForwardKinematics(s, source_motion);
  std::vector<Eigen::Vector3d> joints(s.num_joints()), sites(s.end_sites.size());
  for (int t = 0; t < world.num_frames; ++t) {
    for (int j = 0; j < s.num_joints(); ++j) joints[j] = world.position(t, j);
    for (int e = 0; e < world.num_end_sites; ++e) sites[e] = world.end_site(t, e);
    lows.push_back(lowest(joints, sites));
  }
  std::sort(lows.begin(), lows.end());
  const double index = 0.05 * (lows.size() - 1);
  const size_t i0 = static_cast<size_t>(std::floor(index));
  const size_t i1 = std::min(i0 + 1, lows.size() - 1);
  return lows[i0] + (index - i0) * (lows[i1] - lows[i0]);
}

Motion ToCanonical(const CanonicalRig& rig, const Motion& source_motion, double ground_level) {
  const Skeleton& s = rig.source;
  const int m = rig.motion_root;
  const int n = s.num_joints();
  if (source_motion.num_joints != n) {
    throw std::invalid_argument("ToCanonical: motion has " +
                                std::to_string(source_motion.num_joints) +
                                " joints, the source rig " + std::to_string(n));
  }
  const Eigen::Matrix3d& c = rig.source_to_canonical;
  const Eigen::Quaterniond qc(c);
  const double inv_h = 1.0 / rig.height;
  const WorldMotion world = ForwardKinematics(s, source_motion);

  Motion out;
  out.fps = source_motion.fps;
  out.num_frames = source_motion.num_frames;
  out.num_joints = n - m;
  out.rotations.resize(static_cast<size_t>(out.num_frames) * out.num_joints);
  out.translations.resize(out.rotations.size());
  std::vector<Eigen::Quaterniond> canonical_world(out.num_joints);
  for (int t = 0; t < out.num_frames; ++t) {
    for (int j = m; j < n; ++j) {
      const int k = j - m;
      canonical_world[k] =
          Conjugated(qc, world.rotation(t, j) * rig.reference_world[j].conjugate());
      if (j == m) {
        out.rotation(t, k) = canonical_world[k];
        out.translation(t, k) = c * (world.position(t, j) - ground_level * rig.up) * inv_h;
      } else {
        const int p = s.parents[j];
        out.rotation(t, k) = (canonical_world[p - m].conjugate() * canonical_world[k]).normalized();
        out.translation(t, k) =
            c * (rig.reference_world[p] * source_motion.translation(t, j)) * inv_h;
      }
    }
  }
  return out;
}

Motion FoldedTrack(const CanonicalRig& rig, const Motion& source_motion) {
  const int m = rig.motion_root;
  Motion track;
  track.fps = source_motion.fps;
  track.num_frames = source_motion.num_frames;
  track.num_joints = m;
  track.rotations.reserve(static_cast<size_t>(track.num_frames) * m);
  track.translations.reserve(track.rotations.capacity());
  for (int t = 0; t < source_motion.num_frames; ++t) {
    for (int a = 0; a < m; ++a) {
      track.rotations.push_back(source_motion.rotation(t, a));
      track.translations.push_back(source_motion.translation(t, a));
    }
  }
  return track;
}

Motion FromCanonical(const CanonicalRig& rig, const Motion& canonical_motion, double ground_level,
                     const Motion* folded_track, int folded_start) {
  const Skeleton& s = rig.source;
  const int m = rig.motion_root;
  const int n = s.num_joints();
  if (canonical_motion.num_joints != n - m) {
    throw std::invalid_argument("FromCanonical: motion has " +
                                std::to_string(canonical_motion.num_joints) +
                                " joints, the canonical rig " + std::to_string(n - m));
  }
  const Eigen::Matrix3d& c = rig.source_to_canonical;
  const Eigen::Quaterniond qc(c);
  const Eigen::Quaterniond qc_inv = qc.conjugate();

  Motion out;
  out.fps = canonical_motion.fps;
  out.num_frames = canonical_motion.num_frames;
  out.num_joints = n;
  out.rotations.resize(static_cast<size_t>(out.num_frames) * n);
  out.translations.resize(out.rotations.size());
  // The folded ancestors' constant world transform.
  Eigen::Quaterniond ancestor_rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d ancestor_position = Eigen::Vector3d::Zero();
  for (int a = 0; a < m; ++a) {
    ancestor_position += ancestor_rotation * rig.folded_translations[a];
    ancestor_rotation = (ancestor_rotation * rig.folded_rotations[a]).normalized();
  }
  const Eigen::Quaterniond rest_ancestor_rotation = ancestor_rotation;
  const Eigen::Vector3d rest_ancestor_position = ancestor_position;
  const bool track_fits = folded_track != nullptr && folded_track->num_joints == m && m > 0;
  std::vector<Eigen::Quaterniond> canonical_world(n - m), world(n);
  for (int t = 0; t < out.num_frames; ++t) {
    const int tracked = t + folded_start;
    if (track_fits && tracked >= 0 && tracked < folded_track->num_frames) {
      ancestor_rotation = Eigen::Quaterniond::Identity();
      ancestor_position = Eigen::Vector3d::Zero();
      for (int a = 0; a < m; ++a) {
        out.rotation(t, a) = folded_track->rotation(tracked, a);
        out.translation(t, a) = folded_track->translation(tracked, a);
        ancestor_position += ancestor_rotation * out.translation(t, a);
        ancestor_rotation = (ancestor_rotation * out.rotation(t, a)).normalized();
      }
    } else {
      ancestor_rotation = rest_ancestor_rotation;
      ancestor_position = rest_ancestor_position;
      for (int a = 0; a < m; ++a) {
        out.rotation(t, a) = rig.folded_rotations[a];
        out.translation(t, a) = rig.folded_translations[a];
      }
    }
    for (int j = m; j < n; ++j) {
      const int k = j - m;
      const Eigen::Quaterniond& local = canonical_motion.rotation(t, k);
      canonical_world[k] = k == 0 ? local : canonical_world[s.parents[j] - m] * local;
      world[j] = (qc_inv * canonical_world[k] * qc * rig.reference_world[j]).normalized();
      if (j == m) {
        const Eigen::Vector3d position =
            c.transpose() * canonical_motion.translation(t, k) * rig.height + ground_level * rig.up;
        out.rotation(t, j) = (ancestor_rotation.conjugate() * world[j]).normalized();
        out.translation(t, j) = ancestor_rotation.conjugate() * (position - ancestor_position);
      } else {
        const int p = s.parents[j];
        out.rotation(t, j) = (world[p].conjugate() * world[j]).normalized();
        out.translation(t, j) = rig.reference_world[p].conjugate() *
                                (c.transpose() * canonical_motion.translation(t, k)) * rig.height;
      }
    }
  }
  return out;
}

Eigen::Vector3d EstimateGroundTravel(const Skeleton& canonical, const Motion& canonical_motion) {
  const WorldMotion world = ForwardKinematics(canonical, canonical_motion);
  if (world.num_frames < 2) return Eigen::Vector3d::Zero();
  const int n = world.num_joints;
  auto point = [&](int t, int i) -> const Eigen::Vector3d& {
    return i < n ? world.position(t, i) : world.end_site(t, i - n);
  };
  // Candidates: End Sites and joints without children (feet, not a ground-level root bone).
  std::vector<int> leaves;
  for (int j = 0; j < n; ++j) {
    if (canonical.Children(j).empty()) leaves.push_back(j);
  }
  for (int e = 0; e < world.num_end_sites; ++e) leaves.push_back(n + e);
  Eigen::Vector3d slide = Eigen::Vector3d::Zero();
  for (int t = 0; t + 1 < world.num_frames; ++t) {
    int lowest = leaves[0];
    for (int i : leaves) {
      if (point(t, i).y() < point(t, lowest).y()) lowest = i;
    }
    slide += point(t + 1, lowest) - point(t, lowest);
  }
  Eigen::Vector3d travel = world.position(world.num_frames - 1, 0) - world.position(0, 0) - slide;
  travel.y() = 0;
  return travel;
}

}  // namespace anyrig
