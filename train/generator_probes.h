// Kinematic probes of generated motion (issue: "walks" moves the root at walking speed, "runs"
// faster, "stands still" barely moves, "jumps" lifts the root, "raises the right hand" lifts
// the right hand, "gallops" moves the joints faster than "stands idle"). Measured in the rig's
// canonical form, so every rig is in heights and seconds.
#pragma once

#include "pipeline/motion_codec.h"
#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig::train {

struct MotionProbe {
  double root_speed = 0;        // net ground travel of the root, heights per second
  double root_lift = 0;         // highest root height minus its median, heights
  double left_hand_lift = -1;   // highest minus first height of the left hand / wrist (-1: none)
  double right_hand_lift = -1;
  double joint_speed = 0;       // mean angular speed of the local rotations, rad/s
  double forward = 0;           // cosine between the root's travel and the rig's facing (+Z)
  double ground = 0;            // median over frames of the lowest joint's height, heights
  double left_foot_lift = -1;   // highest minus first height of the left foot / ankle (-1: none)
  double right_foot_lift = -1;
  // Signed turn of the root's heading from the first quarter of the clip to the last, degrees;
  // positive turns left (toward +X when facing +Z with Y up).
  double heading_change = 0;
  // The root's height over its height in the rig's standing reference pose: lowest, median and
  // over the last tenth of the clip.
  double root_height_min = 1, root_height_median = 1, root_height_end = 1;
};

// `motion` is on rig.source (as MotionGenerator returns it).
Result<MotionProbe> MeasureMotion(const pipeline::PreparedRig& rig, const Motion& motion);

}  // namespace anyrig::train
