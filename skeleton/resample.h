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
// With `frames` >= 0, exactly that many frames; those past the source's end hold its last frame
// (an output that must keep a clip's frame count, or cover its whole duration).
Result<Motion> ResampleMotion(const Motion& motion, double fps, int frames = -1);

// Frames at `fps` whose last one lies at or just past the end of `source_frames` at
// `source_fps`: the model-rate frames that cover a whole clip (within 1% of a frame).
int CoveringFrames(int source_frames, double source_fps, double fps);

}  // namespace anyrig
