#include "skeleton/features.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "skeleton/rotation.h"

namespace anyrig {
namespace {

// Horizontal length of the forward axis below which the up axis is blended in: within 30
// degrees of vertical. On the lying and crawling clips of the corpus this halves the per-frame
// heading jitter against 0.2; upright roots (length > 0.5) are unaffected.
constexpr double kHeadingBlendLength = 0.5;

// Rotation about +Y by `angle` as a unit quaternion.
Eigen::Quaterniond YawQuaternion(double angle) {
  return Eigen::Quaterniond(std::cos(0.5 * angle), 0.0, std::sin(0.5 * angle), 0.0);
}

// v expressed in a frame rotated by `angle` about +Y: Ry(-angle) v, with c = cos, s = sin.
Eigen::Vector3d ToFacing(double c, double s, const Eigen::Vector3d& v) {
  return Eigen::Vector3d(c * v.x() - s * v.z(), v.y(), s * v.x() + c * v.z());
}

// First two columns of the rotation matrix of unit quaternion q (what QuaternionTo6D gives).
void Write6D(const Eigen::Quaterniond& q, double* out) {
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  out[0] = 1.0 - 2.0 * (y * y + z * z);
  out[1] = 2.0 * (x * y + w * z);
  out[2] = 2.0 * (x * z - w * y);
  out[3] = 2.0 * (x * y - w * z);
  out[4] = 1.0 - 2.0 * (x * x + z * z);
  out[5] = 2.0 * (y * z + w * x);
}

Eigen::Quaterniond Read6D(const double* in) {
  Vector6d v;
  v << in[0], in[1], in[2], in[3], in[4], in[5];
  return SixDToQuaternion(v);
}

// Cheap structural check (Skeleton::Validate does the full one once, at build time).
Status CheckSkeleton(const Skeleton& skeleton) {
  const int joints = skeleton.num_joints();
  if (joints == 0) return Status::Error("skeleton has no joints");
  if (skeleton.parents.size() != static_cast<size_t>(joints) ||
      skeleton.offsets.size() != static_cast<size_t>(joints) || skeleton.parents[0] != -1) {
    return Status::Error("skeleton arrays are inconsistent (names, parents, offsets, root)");
  }
  for (int j = 1; j < joints; ++j) {
    if (skeleton.parents[j] < 0 || skeleton.parents[j] >= j) {
      return Status::Error("joint '" + skeleton.names[j] + "' must have a parent listed before it");
    }
  }
  return Status::Ok();
}

Status CheckMotion(const Skeleton& skeleton, const Motion& motion) {
  if (Status s = CheckSkeleton(skeleton); !s.ok()) return s;
  const int joints = skeleton.num_joints();
  if (motion.num_joints != joints) {
    return Status::Error("motion has " + std::to_string(motion.num_joints) +
                         " joints, skeleton has " + std::to_string(joints));
  }
  if (motion.num_frames < 0) return Status::Error("motion has a negative frame count");
  const size_t expected = static_cast<size_t>(motion.num_frames) * joints;
  if (motion.rotations.size() != expected || motion.translations.size() != expected) {
    return Status::Error("motion arrays hold " + std::to_string(motion.rotations.size()) +
                         " rotations and " + std::to_string(motion.translations.size()) +
                         " translations, expected " + std::to_string(expected) +
                         " (frames x joints)");
  }
  if (!(motion.fps > 0.0) || !std::isfinite(motion.fps)) {
    return Status::Error("motion fps must be positive, got " + std::to_string(motion.fps));
  }
  return Status::Ok();
}

}  // namespace

const char* DynamicChannelName(int channel) {
  static const char* const kNames[kDynamicFeatureDim] = {
      "q0",  "q1",  "q2",  "q3",  "q4",  "q5", "x0", "x1", "x2", "vq0", "vq1", "vq2", "vq3",
      "vq4", "vq5", "vx0", "vx1", "vx2", "r0", "r1", "r2", "r3", "c",   "t0",  "t1",  "t2"};
  return channel >= 0 && channel < kDynamicFeatureDim ? kNames[channel] : "?";
}

void FrameJointArray::Reset(int frames, int joints, int dimension, double frames_per_second) {
  num_frames = frames;
  num_joints = joints;
  dim = dimension;
  fps = frames_per_second;
  values.assign(static_cast<size_t>(frames) * joints * dimension, 0.0);
}

double FrameHeading(const Eigen::Quaterniond& root_rotation) {
  const Eigen::Quaterniond q = root_rotation.normalized();
  const Eigen::Vector3d forward = q * Eigen::Vector3d::UnitZ();
  double x = forward.x(), z = forward.z();
  const double length = std::hypot(x, z);
  if (length < kHeadingBlendLength) {
    // Near vertical the forward axis' yaw is ill-defined: lean on the up axis, signed so that
    // a pure pitch gives the same direction as the forward axis just before vertical.
    const Eigen::Vector3d up = q * Eigen::Vector3d::UnitY();
    const double weight = (1.0 - length / kHeadingBlendLength) * (forward.y() > 0.0 ? -1.0 : 1.0);
    x += weight * up.x();
    z += weight * up.z();
  }
  if (std::hypot(x, z) < 1e-12) return 0.0;
  return std::atan2(x, z);
}

RootStart MotionRootStart(const Motion& motion, int frame) {
  RootStart start;
  if (frame < 0 || frame >= motion.num_frames || motion.num_joints <= 0 ||
      motion.rotations.size() < static_cast<size_t>(frame + 1) * motion.num_joints ||
      motion.translations.size() < static_cast<size_t>(frame + 1) * motion.num_joints) {
    return start;
  }
  start.heading = FrameHeading(motion.rotation(frame, 0));
  const Eigen::Vector3d& root = motion.translation(frame, 0);
  start.ground_xz = Eigen::Vector2d(root.x(), root.z());
  return start;
}

Status FeatureExtractor::Extract(const Skeleton& skeleton, const Motion& motion,
                                 DynamicFeatures* out) {
  if (Status s = CheckMotion(skeleton, motion); !s.ok()) return s;
  const int frames = motion.num_frames;
  const int joints = skeleton.num_joints();
  const double fps = motion.fps;
  out->Reset(frames, joints, kDynamicFeatureDim, fps);
  if (frames == 0) return Status::Ok();
  world_rotation_.resize(joints);
  world_position_.resize(2 * static_cast<size_t>(joints));
  local_rotation_.resize(2 * static_cast<size_t>(joints));

  const double contact_height = options_.contact_height * options_.height;
  const double contact_speed = options_.contact_speed * options_.height;
  const int* parents = skeleton.parents.data();
  double previous_heading = 0.0, previous_cos = 1.0, previous_sin = 0.0;
  Eigen::Vector3d previous_ground = Eigen::Vector3d::Zero();

  for (int t = 0; t < frames; ++t) {
    Eigen::Vector3d* position = world_position_.data() + static_cast<size_t>(t & 1) * joints;
    const Eigen::Vector3d* previous_position =
        world_position_.data() + static_cast<size_t>((t + 1) & 1) * joints;
    Eigen::Quaterniond* local_rotation =
        local_rotation_.data() + static_cast<size_t>(t & 1) * joints;
    const Eigen::Quaterniond* previous_rotation =
        local_rotation_.data() + static_cast<size_t>((t + 1) & 1) * joints;
    const Eigen::Quaterniond* source_rotation =
        motion.rotations.data() + static_cast<size_t>(t) * joints;
    const Eigen::Vector3d* local_translation =
        motion.translations.data() + static_cast<size_t>(t) * joints;

    // Forward kinematics of this frame.
    for (int j = 0; j < joints; ++j) local_rotation[j] = source_rotation[j].normalized();
    world_rotation_[0] = local_rotation[0];
    position[0] = local_translation[0];
    for (int j = 1; j < joints; ++j) {
      const int p = parents[j];
      position[j] = position[p] + world_rotation_[p] * local_translation[j];
      world_rotation_[j] = world_rotation_[p] * local_rotation[j];
    }

    const double heading = FrameHeading(world_rotation_[0]);
    const double c = std::cos(heading), s = std::sin(heading);
    const Eigen::Vector3d ground(position[0].x(), 0.0, position[0].z());

    for (int j = 0; j < joints; ++j) {
      double* f = out->at(t, j);
      if (j == 0) {
        Write6D((YawQuaternion(-heading) * world_rotation_[0]).normalized(), f + kFeatureQ);
      } else {
        Write6D(local_rotation[j], f + kFeatureQ);
      }
      const Eigen::Vector3d x = ToFacing(c, s, position[j] - ground);
      f[kFeatureX + 0] = x.x();
      f[kFeatureX + 1] = x.y();
      f[kFeatureX + 2] = x.z();
      if (t == 0) {
        f[kFeatureVq + 0] = 1.0;  // identity
        f[kFeatureVq + 4] = 1.0;
      } else {
        Write6D(previous_rotation[j].conjugate() * local_rotation[j], f + kFeatureVq);
      }
      if (j > 0) {
        const Eigen::Vector3d d = local_translation[j] - skeleton.offsets[j];
        f[kFeatureT + 0] = d.x();
        f[kFeatureT + 1] = d.y();
        f[kFeatureT + 2] = d.z();
      }
    }

    // Velocities and contact need the previous frame; frame 0 is filled from frame 1's step.
    if (t > 0) {
      for (int j = 0; j < joints; ++j) {
        const Eigen::Vector3d step = position[j] - previous_position[j];
        const double speed = step.norm() * fps;
        const Eigen::Vector3d v = ToFacing(c, s, step) * fps;
        double* f = out->at(t, j);
        f[kFeatureVx + 0] = v.x();
        f[kFeatureVx + 1] = v.y();
        f[kFeatureVx + 2] = v.z();
        f[kFeatureC] = (position[j].y() < contact_height && speed < contact_speed) ? 1.0 : 0.0;
        if (t == 1) {
          const Eigen::Vector3d v0 = ToFacing(previous_cos, previous_sin, step) * fps;
          double* f0 = out->at(0, j);
          f0[kFeatureVx + 0] = v0.x();
          f0[kFeatureVx + 1] = v0.y();
          f0[kFeatureVx + 2] = v0.z();
          f0[kFeatureC] =
              (previous_position[j].y() < contact_height && speed < contact_speed) ? 1.0 : 0.0;
        }
      }
    } else if (frames == 1) {
      for (int j = 0; j < joints; ++j) {
        out->at(0, j)[kFeatureC] = position[j].y() < contact_height ? 1.0 : 0.0;
      }
    }

    double* root = out->at(t, 0);
    if (t > 0) {
      const Eigen::Vector3d d = ToFacing(previous_cos, previous_sin, ground - previous_ground);
      root[kFeatureR + 0] = std::remainder(heading - previous_heading, 2.0 * M_PI);
      root[kFeatureR + 1] = d.x();
      root[kFeatureR + 2] = d.z();
    }
    root[kFeatureR + 3] = position[0].y();

    previous_heading = heading;
    previous_cos = c;
    previous_sin = s;
    previous_ground = ground;
  }
  return Status::Ok();
}

Result<DynamicFeatures> ComputeDynamicFeatures(const Skeleton& skeleton, const Motion& motion,
                                               const FeatureOptions& options) {
  FeatureExtractor extractor(options);
  DynamicFeatures features;
  if (Status s = extractor.Extract(skeleton, motion, &features); !s.ok()) return s;
  return features;
}

OutputFeatures DynamicToOutput(const DynamicFeatures& dynamic) {
  OutputFeatures out;
  out.Reset(dynamic.num_frames, dynamic.num_joints, kOutputFeatureDim, dynamic.fps);
  for (int t = 0; t < dynamic.num_frames; ++t) {
    for (int j = 0; j < dynamic.num_joints; ++j) {
      const double* in = dynamic.at(t, j);
      double* o = out.at(t, j);
      std::copy(in + kFeatureQ, in + kFeatureQ + 6, o + kOutputQ);
      std::copy(in + kFeatureT, in + kFeatureT + 3, o + kOutputT);
      std::copy(in + kFeatureR, in + kFeatureR + 4, o + kOutputR);
      o[kOutputC] = in[kFeatureC];
    }
  }
  return out;
}

Result<Motion> OutputToMotion(const Skeleton& skeleton, const OutputFeatures& output,
                              const RootStart& start) {
  if (Status s = CheckSkeleton(skeleton); !s.ok()) return s;
  const int joints = skeleton.num_joints();
  if (output.dim != kOutputFeatureDim) {
    return Status::Error("output features have " + std::to_string(output.dim) +
                         " values per joint, expected " + std::to_string(kOutputFeatureDim));
  }
  if (output.num_joints != joints) {
    return Status::Error("output features have " + std::to_string(output.num_joints) +
                         " joints, skeleton has " + std::to_string(joints));
  }
  if (output.num_frames < 0 ||
      output.values.size() != static_cast<size_t>(output.num_frames) * joints * kOutputFeatureDim) {
    return Status::Error("output feature array holds " + std::to_string(output.values.size()) +
                         " values, expected frames x joints x 14");
  }
  if (!(output.fps > 0.0) || !std::isfinite(output.fps)) {
    return Status::Error("output features fps must be positive, got " + std::to_string(output.fps));
  }
  Motion motion;
  motion.fps = output.fps;
  motion.num_frames = output.num_frames;
  motion.num_joints = joints;
  const size_t count = static_cast<size_t>(output.num_frames) * joints;
  motion.rotations.resize(count);
  motion.translations.resize(count);

  double heading = start.heading;
  Eigen::Vector3d ground(start.ground_xz.x(), 0.0, start.ground_xz.y());
  for (int t = 0; t < output.num_frames; ++t) {
    const double* root = output.at(t, 0);
    if (t > 0) {
      // Displacement is in the previous facing frame: rotate by the old heading, then turn.
      const double c = std::cos(heading), s = std::sin(heading);
      const double dx = root[kOutputR + 1], dz = root[kOutputR + 2];
      ground.x() += c * dx + s * dz;
      ground.z() += -s * dx + c * dz;
      heading += root[kOutputR + 0];
    }
    motion.rotation(t, 0) = (YawQuaternion(heading) * Read6D(root + kOutputQ)).normalized();
    motion.translation(t, 0) = Eigen::Vector3d(ground.x(), root[kOutputR + 3], ground.z());
    for (int j = 1; j < joints; ++j) {
      const double* o = output.at(t, j);
      motion.rotation(t, j) = Read6D(o + kOutputQ);
      motion.translation(t, j) =
          skeleton.offsets[j] + Eigen::Vector3d(o[kOutputT + 0], o[kOutputT + 1], o[kOutputT + 2]);
    }
  }
  return motion;
}

std::vector<bool> AnimatedTranslationJoints(const Skeleton& skeleton, const Motion& motion,
                                            double tolerance) {
  const int joints = skeleton.num_joints();
  std::vector<bool> animated(joints, false);
  if (motion.num_joints != joints ||
      motion.translations.size() != static_cast<size_t>(std::max(motion.num_frames, 0)) * joints) {
    return animated;
  }
  for (int t = 0; t < motion.num_frames; ++t) {
    for (int j = 1; j < joints; ++j) {
      if (!animated[j] && (motion.translation(t, j) - skeleton.offsets[j]).norm() > tolerance) {
        animated[j] = true;
      }
    }
  }
  return animated;
}

Status FoldTranslationsIntoParents(const Skeleton& skeleton,
                                   const std::vector<bool>& has_translation_channel,
                                   Motion* motion) {
  if (Status s = CheckMotion(skeleton, *motion); !s.ok()) return s;
  const int joints = skeleton.num_joints();
  if (static_cast<int>(has_translation_channel.size()) != joints) {
    return Status::Error("translation channel mask has " +
                         std::to_string(has_translation_channel.size()) +
                         " entries, skeleton has " + std::to_string(joints) + " joints");
  }
  std::vector<Eigen::Quaterniond> delta(joints);  // [J] rotation added on the joint's right
  std::vector<double> moved(joints);              // [J] distance of the deciding child
  for (int t = 0; t < motion->num_frames; ++t) {
    std::fill(delta.begin(), delta.end(), Eigen::Quaterniond::Identity());
    std::fill(moved.begin(), moved.end(), 0.0);
    for (int j = 1; j < joints; ++j) {
      if (has_translation_channel[j]) continue;
      const Eigen::Vector3d& offset = skeleton.offsets[j];
      const Eigen::Vector3d& translation = motion->translation(t, j);
      const double distance = (translation - offset).norm();
      const int p = skeleton.parents[j];
      if (distance > moved[p] && offset.norm() > 1e-12 && translation.norm() > 1e-12) {
        moved[p] = distance;
        delta[p] = Eigen::Quaterniond::FromTwoVectors(offset, translation);
      }
      motion->translation(t, j) = offset;
    }
    for (int j = 0; j < joints; ++j) {
      Eigen::Quaterniond& r = motion->rotation(t, j);
      const int p = skeleton.parents[j];
      if (p >= 0) r = delta[p].conjugate() * r;
      r = (r * delta[j]).normalized();
    }
  }
  return Status::Ok();
}

StaticFeatures ComputeStaticFeatures(const Skeleton& skeleton) {
  StaticFeatures s;
  const int joints = skeleton.num_joints();
  s.num_joints = joints;
  s.global_position.assign(3 * static_cast<size_t>(joints), 0.0);
  s.local_offset.assign(3 * static_cast<size_t>(joints), 0.0);
  s.depth.assign(joints, 0);
  std::vector<Eigen::Vector3d> global(joints, Eigen::Vector3d::Zero());
  for (int j = 1; j < joints; ++j) {
    const int p = skeleton.parents[j];
    global[j] = global[p] + skeleton.offsets[j];
    s.depth[j] = s.depth[p] + 1;
    for (int k = 0; k < 3; ++k) {
      s.global_position[3 * j + k] = global[j][k];
      s.local_offset[3 * j + k] = skeleton.offsets[j][k];
    }
    const double depth = s.depth[j];
    const double inverse_depth = 1.0 / (1.0 + depth);
    s.edge_source.push_back(p);
    s.edge_target.push_back(j);
    s.edge_source.push_back(j);
    s.edge_target.push_back(p);
    for (int e = 0; e < 2; ++e) {
      s.edge_features.push_back(depth);
      s.edge_features.push_back(inverse_depth);
    }
  }
  return s;
}

}  // namespace anyrig
