// Tokenizer metrics (DESIGN.md section 8), per clip then averaged:
//   JR  mean geodesic angle (rad) of local rotations over joints that have children
//   RT  root XZ trajectory error
//   JP  mean joint position error (world, the window path integrated from the clip's start)
//   JPL the same in each frame's facing frame (root on the ground, heading removed): the pose
//       error without the drift of the integrated path
//   FS  foot skating: horizontal speed of the reconstruction where the source is in contact
//   GP  ground penetration: depth of the lowest joint under the ground, per frame
// Lengths are in % of the rig height, and in cm where the rig's unit is known. Retargeting
// error as SAME: mean squared global position error / height^2 x 1000 on rig variants with
// known ground truth.
#pragma once

#include <string>
#include <vector>

#include "pipeline/motion_codec.h"
#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig::train {

struct ClipMetrics {
  double jr = 0, rt = 0, jp = 0, fs = 0, gp = 0;  // rad, then % height (FS: % height per s)
  double jp_local = 0;                            // % height
  double jp_cm = -1, rt_cm = -1, jp_local_cm = -1;  // -1 where the unit is unknown
  int frames = 0;
};

// Reconstruction of one prepared clip compared with its canonical ground truth.
ClipMetrics EvaluateReconstruction(const pipeline::MotionCodec& codec,
                                   const pipeline::PreparedClip& clip);
// The same metrics for the rest-pose baseline: every joint at its reference pose, the root
// on the true trajectory (what a model that learned nothing but the root would score).
ClipMetrics EvaluateRestPoseBaseline(const pipeline::PreparedClip& clip);
// Metrics between two canonical motions of one canonical rig.
ClipMetrics CompareCanonical(const Skeleton& canonical, const Motion& truth, const Motion& test,
                             const std::vector<double>& contact,  // [T*J] of the truth
                             double height_cm);

// Rig variants with known ground truth (the source motion replayed on the variant):
//   internal: every bone length scaled by a seeded factor in [0.8, 1.25] (mirror pairs alike);
//   cross:    a joint inserted in the middle of every limb bone and every joint renamed to
//             another naming convention (Left/Right prefixes).
struct RigVariant {
  Skeleton skeleton;
  Motion motion;                  // the ground truth
  std::vector<int> source_joint;  // per joint: the joint of the source rig, -1 if inserted
};
RigVariant MakeBoneLengthVariant(const Skeleton& skeleton, const Motion& motion, uint64_t seed);
RigVariant MakeInsertRenameVariant(const Skeleton& skeleton, const Motion& motion);
// The rig with other proportions: bones inside the side chains that name a leg (leg, foot,
// thigh, ...) scaled by `legs`, those of the other side chains (arms, wings) by `arms`, every
// other bone by `rest`; the path scales with the body, as MakeBoneLengthVariant's does.
RigVariant MakeProportionVariant(const Skeleton& skeleton, const Motion& motion, double arms,
                                 double legs, double rest);
// The clip holding each joint's mean local rotation and translation (chordal mean over the
// frames) below the path joint; the path joint and its ancestors move as in `motion`. The
// plain baseline a reconstruction must beat.
Motion MeanPoseMotion(const Skeleton& skeleton, const Motion& motion);
// Mean over frames and joints (End Sites included) of the world distance between two motions
// of one skeleton, divided by `height`: the error a user sees, heading and path kept.
// With `relative_to_root`, each position is taken from its frame's path joint, still in world
// axes: the pose error with the heading kept, without the drift of the integrated path.
double MeanWorldError(const Skeleton& skeleton, const Motion& a, const Motion& b, double height,
                      bool relative_to_root = false);
// The source rig's reference pose carried onto its variant (inserted joints at identity) as
// a pinned reference: the variant then differs from the source in bones and names only, not
// in the pose its rotations are measured from. (A variant without a matching profile
// otherwise gets the reference a user's unprofiled rig gets: its rest pose.)
ReferencePoseSpec CarriedReferencePose(const RigVariant& variant, const Pose& source_reference);

// SAME's retargeting error of `result` against `truth` (same skeleton): mean over joints and
// frames of |p - p*|^2 / height^2 x 1000, with both paths starting at the truth's start.
// With `relative_to_root`, positions are taken relative to each frame's root position (the
// pose error without the drift of the root's integrated path).
double RetargetError(const Skeleton& skeleton, const Motion& truth, const Motion& result,
                     double height, bool relative_to_root = false);

}  // namespace anyrig::train
