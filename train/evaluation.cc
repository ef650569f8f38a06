#include "train/evaluation.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <random>

#include "skeleton/canonical.h"
#include "skeleton/features.h"
#include "skeleton/kinematics.h"
#include "skeleton/rotation.h"
#include "train/rig_variants.h"

namespace anyrig::train {

ClipMetrics CompareCanonical(const Skeleton& s, const Motion& truth, const Motion& test,
                             const std::vector<double>& contact, double height_cm) {
  ClipMetrics m;
  const int T = std::min(truth.num_frames, test.num_frames), J = s.num_joints();
  m.frames = T;
  if (T == 0) return m;
  const WorldMotion a = ForwardKinematics(s, truth), b = ForwardKinematics(s, test);
  std::vector<bool> has_child(J, false);
  for (int j = 1; j < J; ++j) has_child[s.parents[j]] = true;
  double jr = 0, jp = 0, jpl = 0, rt = 0, fs = 0, gp = 0;
  long jr_n = 0, fs_n = 0;
  for (int t = 0; t < T; ++t) {
    double lowest = 1e9;
    // facing frames: root on the ground, heading removed
    const auto facing = [&](const WorldMotion& w, const Motion& m) {
      const double h = FrameHeading(m.rotation(t, 0));
      const Eigen::Quaterniond unturn(Eigen::AngleAxisd(-h, Eigen::Vector3d::UnitY()));
      Eigen::Vector3d g = w.position(t, 0);
      g.y() = 0;
      std::vector<Eigen::Vector3d> out(J);
      for (int j = 0; j < J; ++j) out[j] = unturn * (w.position(t, j) - g);
      return out;
    };
    const std::vector<Eigen::Vector3d> fa = facing(a, truth), fb = facing(b, test);
    for (int j = 0; j < J; ++j) {
      jpl += (fa[j] - fb[j]).norm();
      if (has_child[j]) {
        jr += GeodesicAngle(truth.rotation(t, j), test.rotation(t, j));
        ++jr_n;
      }
      jp += (a.position(t, j) - b.position(t, j)).norm();
      lowest = std::min(lowest, b.position(t, j).y());
      if (t > 0 && contact[static_cast<size_t>(t) * J + j] > 0.5) {
        Eigen::Vector3d d = b.position(t, j) - b.position(t - 1, j);
        d.y() = 0;
        fs += d.norm() * test.fps;
        ++fs_n;
      }
    }
    Eigen::Vector3d r = a.position(t, 0) - b.position(t, 0);
    r.y() = 0;
    rt += r.norm();
    gp += std::max(0.0, -lowest);
  }
  m.jr = jr / std::max(1L, jr_n);
  m.jp = 100 * jp / (static_cast<double>(T) * J);
  m.jp_local = 100 * jpl / (static_cast<double>(T) * J);
  m.rt = 100 * rt / T;
  m.fs = 100 * fs / std::max(1L, fs_n);
  m.gp = 100 * gp / T;
  if (height_cm > 0) {
    m.jp_cm = m.jp / 100 * height_cm;
    m.rt_cm = m.rt / 100 * height_cm;
    m.jp_local_cm = m.jp_local / 100 * height_cm;
  }
  return m;
}

namespace {
std::vector<double> ContactOf(const pipeline::PreparedClip& clip) {
  const DynamicFeatures& f = clip.features.features;
  std::vector<double> c(static_cast<size_t>(f.num_frames) * f.num_joints);
  for (int t = 0; t < f.num_frames; ++t) {
    for (int j = 0; j < f.num_joints; ++j) c[static_cast<size_t>(t) * f.num_joints + j] = f.at(t, j)[kFeatureC];
  }
  return c;
}
double HeightCm(const pipeline::PreparedClip& clip) {
  return clip.target.canonical.cm_per_unit ? clip.target.canonical.height * *clip.target.canonical.cm_per_unit
                                           : -1.0;
}
}  // namespace

ClipMetrics EvaluateReconstruction(const pipeline::MotionCodec& codec,
                                   const pipeline::PreparedClip& clip) {
  const torch::Tensor out = codec.ReconstructFeatures(clip, clip.target).to(torch::kDouble).contiguous();
  OutputFeatures o;
  o.Reset(static_cast<int>(out.size(0)), static_cast<int>(out.size(1)), kOutputFeatureDim,
          clip.features.canonical.fps);
  std::copy(out.data_ptr<double>(), out.data_ptr<double>() + out.numel(), o.values.begin());
  auto recon = OutputToMotion(clip.target.canonical.skeleton, o, MotionRootStart(clip.features.canonical, 0));
  recon->fps = clip.features.canonical.fps;
  return CompareCanonical(clip.target.canonical.skeleton, clip.features.canonical, *recon,
                          ContactOf(clip), HeightCm(clip));
}

ClipMetrics EvaluateRestPoseBaseline(const pipeline::PreparedClip& clip) {
  const Skeleton& s = clip.target.canonical.skeleton;
  Motion rest = clip.features.canonical;
  for (int t = 0; t < rest.num_frames; ++t) {
    for (int j = 1; j < rest.num_joints; ++j) {
      rest.rotation(t, j) = Eigen::Quaterniond::Identity();
      rest.translation(t, j) = s.offsets[j];
    }
  }
  return CompareCanonical(s, clip.features.canonical, rest, ContactOf(clip), HeightCm(clip));
}

namespace {
double VerticalExtent(const Skeleton& s, const Motion& m) {
  const WorldMotion w = ForwardKinematics(s, m);
  double lo = 1e300, hi = -1e300;
  for (int j = 0; j < s.num_joints(); ++j) {
    lo = std::min(lo, w.position(0, j).y());
    hi = std::max(hi, w.position(0, j).y());
  }
  return hi - lo;
}
}  // namespace

// The joint that carries the clip's path: the first whose translation moves (Bandai's Hips
// under a static joint_Root), else joint 0.
int PathJoint(const Skeleton& skeleton, const Motion& motion) {
  auto root = FindMotionRoot(skeleton, motion);
  return root.ok() ? *root : 0;
}

namespace {

// The rig with joint j's OFFSET scaled by bone[j] (joints below the path joint) and End Site e
// by site[e], the motion replayed with the same rotations; the path scales with the body about
// where it starts, as a taller performer's would.
RigVariant ScaledVariant(const Skeleton& skeleton, const Motion& motion, const std::vector<double>& bone,
                         const std::vector<double>& site) {
  const int J = skeleton.num_joints();
  const int path = PathJoint(skeleton, motion);
  RigVariant v;
  v.skeleton = skeleton;
  v.motion = motion;
  for (int j = 0; j < J; ++j) v.source_joint.push_back(j);
  for (int j = path + 1; j < J; ++j) v.skeleton.offsets[j] = skeleton.offsets[j] * bone[j];
  for (size_t e = 0; e < v.skeleton.end_sites.size(); ++e) v.skeleton.end_sites[e].offset *= site[e];
  for (int t = 0; t < motion.num_frames; ++t) {
    for (int j = path + 1; j < J; ++j) {
      v.motion.translation(t, j) = motion.translation(t, j) - skeleton.offsets[j] + v.skeleton.offsets[j];
    }
  }
  const double ratio = VerticalExtent(v.skeleton, v.motion) / VerticalExtent(skeleton, motion);
  if (motion.num_frames > 0) {
    const Eigen::Vector3d start = motion.translation(0, path);
    for (int t = 0; t < motion.num_frames; ++t) {
      const Eigen::Vector3d d = motion.translation(t, path) - start;
      Eigen::Vector3d p = start + d * ratio;
      p.y() = motion.translation(t, path).y() * ratio;
      v.motion.translation(t, path) = p;
    }
  }
  return v;
}

}  // namespace

RigVariant MakeBoneLengthVariant(const Skeleton& skeleton, const Motion& motion, uint64_t seed) {
  const int J = skeleton.num_joints();
  const int path = PathJoint(skeleton, motion);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> factor(std::log(0.8), std::log(1.25));
  std::vector<double> f(J, 1.0);
  for (int j = path + 1; j < J; ++j) f[j] = std::exp(factor(rng));
  for (const auto& [l, r] : FindSidePairs(skeleton)) f[r] = f[l];
  std::vector<double> sites;
  for (const EndSite& e : skeleton.end_sites) sites.push_back(f[e.parent]);
  return ScaledVariant(skeleton, motion, f, sites);
}


RigVariant MakeProportionVariant(const Skeleton& skeleton, const Motion& motion, double arms,
                                 double legs, double rest) {
  const int J = skeleton.num_joints();
  const int path = PathJoint(skeleton, motion);
  std::vector<int> side(J, 0);  // 0: not sided, 1: arm-like chain, 2: leg chain
  for (const auto& [l, r] : FindSidePairs(skeleton)) side[l] = side[r] = 1;
  auto leg_word = [](std::string n) {
    for (char& c : n) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    for (const char* w : {"leg", "foot", "toe", "thigh", "knee", "shin", "calf", "ankle", "femur",
                          "tibia", "hip"}) {
      if (n.find(w) != std::string::npos) return true;
    }
    return false;
  };
  // A chain is a leg when any of its joints names one; chains start at a sided joint whose
  // parent is not sided.
  std::vector<int> chain(J, -1);
  for (int j = 0; j < J; ++j) {
    if (side[j] == 0) continue;
    const int p = skeleton.parents[j];
    chain[j] = p >= 0 && side[p] != 0 ? chain[p] : j;
  }
  std::vector<bool> leg(J, false);
  for (int j = 0; j < J; ++j) {
    if (chain[j] >= 0 && leg_word(skeleton.names[j])) leg[chain[j]] = true;
  }
  std::vector<double> f(J, 1.0), sites;
  for (int j = path + 1; j < J; ++j) {
    const int p = skeleton.parents[j];
    const bool in_chain = side[j] != 0 && p >= 0 && side[p] != 0;
    f[j] = in_chain ? (leg[chain[j]] ? legs : arms) : rest;
  }
  for (const EndSite& e : skeleton.end_sites) {
    sites.push_back(side[e.parent] != 0 ? (leg[chain[e.parent]] ? legs : arms) : rest);
  }
  return ScaledVariant(skeleton, motion, f, sites);
}

Motion MeanPoseMotion(const Skeleton& skeleton, const Motion& motion) {
  const int J = skeleton.num_joints();
  const int path = PathJoint(skeleton, motion);
  Motion out = motion;
  for (int j = path + 1; j < J; ++j) {
    Eigen::Vector4d sum = Eigen::Vector4d::Zero();
    Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
    for (int t = 0; t < motion.num_frames; ++t) {
      Eigen::Vector4d q = motion.rotation(t, j).coeffs();
      if (q.dot(motion.rotation(0, j).coeffs()) < 0) q = -q;
      sum += q;
      t_sum += motion.translation(t, j);
    }
    const Eigen::Quaterniond mean =
        sum.norm() > 1e-12 ? Eigen::Quaterniond(sum.normalized()) : motion.rotation(0, j);
    for (int t = 0; t < motion.num_frames; ++t) {
      out.rotation(t, j) = mean;
      out.translation(t, j) = t_sum / motion.num_frames;
    }
  }
  return out;
}

double MeanWorldError(const Skeleton& skeleton, const Motion& a, const Motion& b, double height,
                      bool relative_to_root) {
  const WorldMotion wa = ForwardKinematics(skeleton, a), wb = ForwardKinematics(skeleton, b);
  const int frames = std::min(wa.num_frames, wb.num_frames);
  const int root = PathJoint(skeleton, a);
  double sum = 0;
  long count = 0;
  for (int t = 0; t < frames; ++t) {
    const Eigen::Vector3d shift = relative_to_root ? Eigen::Vector3d(wb.position(t, root) - wa.position(t, root))
                                                   : Eigen::Vector3d::Zero();
    for (int j = 0; j < wa.num_joints; ++j, ++count) sum += (wa.position(t, j) + shift - wb.position(t, j)).norm();
    for (int e = 0; e < wa.num_end_sites; ++e, ++count) sum += (wa.end_site(t, e) + shift - wb.end_site(t, e)).norm();
  }
  return count > 0 ? sum / count / height : 0.0;
}

RigVariant MakeInsertRenameVariant(const Skeleton& skeleton, const Motion& motion) {
  const int J = skeleton.num_joints();
  std::vector<bool> sided(J, false);
  for (const auto& [l, r] : FindSidePairs(skeleton)) sided[l] = sided[r] = true;
  std::vector<bool> insert(J, false);
  for (int j = 1; j < J; ++j) {
    insert[j] = sided[j] && sided[skeleton.parents[j]] && skeleton.offsets[j].norm() > 1e-9;
  }
  RigVariant v;
  std::vector<int> index(J, -1);
  std::vector<int> source_of;  // new joint -> original joint (-1 - j for the inserted mid of j)
  for (int j = 0; j < J; ++j) {
    const int parent = j == 0 ? -1 : index[skeleton.parents[j]];
    if (insert[j]) {
      v.skeleton.names.push_back("Mid" + OtherSideConvention(skeleton.names[j]));
      v.skeleton.parents.push_back(parent);
      v.skeleton.offsets.push_back(skeleton.offsets[j] * 0.5);
      v.skeleton.channels.push_back({Channel::kZrotation, Channel::kXrotation, Channel::kYrotation});
      source_of.push_back(-1 - j);
    }
    index[j] = static_cast<int>(v.skeleton.names.size());
    v.skeleton.names.push_back(OtherSideConvention(skeleton.names[j]));
    v.skeleton.parents.push_back(insert[j] ? index[j] - 1 : parent);
    v.skeleton.offsets.push_back(insert[j] ? skeleton.offsets[j] * 0.5 : skeleton.offsets[j]);
    v.skeleton.channels.push_back(skeleton.channels[j]);
    source_of.push_back(j);
  }
  for (EndSite e : skeleton.end_sites) {
    e.parent = index[e.parent];
    v.skeleton.end_sites.push_back(e);
  }
  const int N = v.skeleton.num_joints();
  for (int k = 0; k < N; ++k) v.source_joint.push_back(std::max(-1, source_of[k]));
  v.motion = Motion::RestPose(v.skeleton, motion.num_frames, motion.fps);
  for (int t = 0; t < motion.num_frames; ++t) {
    for (int k = 0; k < N; ++k) {
      const int j = source_of[k];
      if (j < 0) continue;  // the inserted joint stays at rest: identity, half the bone
      v.motion.rotation(t, k) = motion.rotation(t, j);
      v.motion.translation(t, k) =
          motion.translation(t, j) - skeleton.offsets[j] + v.skeleton.offsets[k];
    }
  }
  return v;
}

ReferencePoseSpec CarriedReferencePose(const RigVariant& variant, const Pose& source_reference) {
  Pose pose = RestPose(variant.skeleton);
  for (int k = 0; k < variant.skeleton.num_joints(); ++k) {
    const int j = variant.source_joint[k];
    if (j >= 0) pose.rotations[k] = source_reference.rotations[j];
  }
  return PinPose(variant.skeleton, pose, EulerOrder{2, 0, 1}, "carried from the source rig");
}

double RetargetError(const Skeleton& skeleton, const Motion& truth, const Motion& result,
                     double height, bool relative_to_root) {
  const WorldMotion a = ForwardKinematics(skeleton, truth), b = ForwardKinematics(skeleton, result);
  const int T = std::min(truth.num_frames, result.num_frames), J = skeleton.num_joints();
  if (T == 0) return 0;
  const int root = PathJoint(skeleton, truth);
  Eigen::Vector3d shift = a.position(0, root) - b.position(0, root);
  shift.y() = 0;
  double sum = 0;
  for (int t = 0; t < T; ++t) {
    const Eigen::Vector3d offset =
        relative_to_root ? Eigen::Vector3d(a.position(t, root) - b.position(t, root)) : shift;
    for (int j = 0; j < J; ++j) sum += (a.position(t, j) - b.position(t, j) - offset).squaredNorm();
  }
  return sum / (static_cast<double>(T) * J) / (height * height) * 1000.0;
}

}  // namespace anyrig::train
