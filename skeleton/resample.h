// Resampling a motion to another frame rate: quaternion slerp for rotations, linear
// interpolation for translations (the root's and any animated one).
#pragma once

#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig {

// Output frame k lies at time k / fps; frames run while that time is within the source's
// duration (num_frames - 1) / source fps (or 1% of a target frame past it: then the last source
// frame, so a frame time printed to a few digits loses no frame), so 120 -> 20 keeps every 6th
// frame exactly and
// 20 -> 60 adds two interpolated frames between each pair. A target frame that coincides
// with a source frame (within 1e-9 of a frame) is a copy of it. Errors on fps <= 0 or
// non-finite fps (target or source).
Result<Motion> ResampleMotion(const Motion& motion, double fps);

}  // namespace anyrig
