// The path every model takes through a clip: source rig -> canonical form -> motion features
// [T, J, 26], and back from 14-D output features [T, J, 14] to a motion on the source rig.
// `anyrig bvh convert --via-features`, the data sets of train/ and the decoders all use it.
#pragma once

#include "skeleton/canonical.h"
#include "skeleton/features.h"
#include "skeleton/rig_profile.h"
#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig {

struct FeatureClip {
  CanonicalRig rig;          // canonical rig and the exact map back to the source rig
  double ground_level = 0;   // source units along rig.up, estimated from the clip
  Motion canonical;          // the clip on rig.skeleton
  DynamicFeatures features;  // F_m of `canonical`, [T, J, 26]
  Motion folded_track;       // the source's folded ancestors per frame (see FromCanonical)
};

// Source clip -> canonical form -> features. Errors name `name` (a file) and the stage.
Result<FeatureClip> EncodeClip(const Skeleton& source, const Motion& motion,
                               const RigProfile& profile, const std::string& name,
                               const FeatureOptions& options = {});

// Output features on clip.rig.skeleton -> motion on the source rig, starting where the clip's
// canonical frame `start_frame` starts (so a window cut there lands in place); the folded
// ancestors follow the clip's own track where it has the frame.
Result<Motion> DecodeClip(const FeatureClip& clip, const OutputFeatures& output,
                          int start_frame = 0);

// Largest distance between the world positions of the same joint and frame in two motions of
// one skeleton (frames past the shorter one are ignored).
double LargestJointDistance(const Skeleton& skeleton, const Motion& a, const Motion& b);

}  // namespace anyrig
