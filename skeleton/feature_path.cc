#include "skeleton/feature_path.h"

#include <algorithm>

#include "skeleton/kinematics.h"

namespace anyrig {

Result<FeatureClip> EncodeClip(const Skeleton& source, const Motion& motion,
                               const RigProfile& profile, const std::string& name,
                               const FeatureOptions& options) {
  Result<CanonicalRig> rig = MakeCanonicalRig(source, motion, profile);
  if (!rig.ok()) return rig.status().WithPrefix(name + ": canonical form");
  FeatureClip clip;
  clip.rig = std::move(rig).value();
  clip.ground_level = EstimateGroundLevel(clip.rig, motion);
  clip.canonical = ToCanonical(clip.rig, motion, clip.ground_level);
  clip.folded_track = FoldedTrack(clip.rig, motion);
  Result<DynamicFeatures> features =
      ComputeDynamicFeatures(clip.rig.skeleton, clip.canonical, options);
  if (!features.ok()) return features.status().WithPrefix(name + ": features");
  clip.features = std::move(features).value();
  return clip;
}

Result<Motion> DecodeClip(const FeatureClip& clip, const OutputFeatures& output,
                          int start_frame) {
  Result<Motion> decoded = OutputToMotion(clip.rig.skeleton, output,
                                          MotionRootStart(clip.canonical, start_frame));
  if (!decoded.ok()) return decoded.status().WithPrefix("feature inverse");
  decoded->fps = output.fps > 0 ? output.fps : clip.canonical.fps;
  return FromCanonical(clip.rig, *decoded, clip.ground_level, &clip.folded_track, start_frame);
}

double LargestJointDistance(const Skeleton& skeleton, const Motion& a, const Motion& b) {
  const WorldMotion wa = ForwardKinematics(skeleton, a), wb = ForwardKinematics(skeleton, b);
  const size_t n = std::min(wa.positions.size(), wb.positions.size());
  double worst = 0.0;
  for (size_t i = 0; i < n; ++i) worst = std::max(worst, (wa.positions[i] - wb.positions[i]).norm());
  return worst;
}

}  // namespace anyrig
