#include "skeleton/resample.h"

#include <cmath>
#include <string>

namespace anyrig {

int CoveringFrames(int source_frames, double source_fps, double fps) {
  if (source_frames <= 0) return 0;
  const double span = (source_frames - 1) * fps / source_fps;
  return static_cast<int>(std::ceil(span - 1e-2)) + 1;
}

Result<Motion> ResampleMotion(const Motion& motion, double fps, int frames) {
  if (!(fps > 0) || !std::isfinite(fps)) {
    return Status::Error("target fps must be a positive number, got " + std::to_string(fps));
  }
  if (!(motion.fps > 0) || !std::isfinite(motion.fps)) {
    return Status::Error("source fps must be a positive number, got " + std::to_string(motion.fps));
  }
  Motion out;
  out.fps = fps;
  out.num_joints = motion.num_joints;
  if (motion.num_frames == 0) return out;
  const double ratio = motion.fps / fps;  // source frames per target frame
  // Count with a slack of 1% of a target frame: a BVH frame time is printed to a few digits
  // (CMU's 0.008333 reads as 120.005 fps), so the source's duration can fall a hair short of
  // its last target frame, which would otherwise be dropped (343 frames at 120 -> 20 fps -> 120
  // came back as 337). That frame holds the source's last frame.
  out.num_frames = frames >= 0 ? frames
                               : static_cast<int>(std::floor((motion.num_frames - 1) / ratio + 1e-2)) + 1;
  const int j_count = motion.num_joints;
  out.rotations.resize(static_cast<size_t>(out.num_frames) * j_count);
  out.translations.resize(out.rotations.size());
  for (int k = 0; k < out.num_frames; ++k) {
    const double source_frame = k * ratio;
    int i0 = static_cast<int>(std::floor(source_frame));
    double a = source_frame - i0;
    if (a > 1.0 - 1e-9) {  // lands on the next frame up to rounding
      ++i0;
      a = 0.0;
    }
    if (i0 >= motion.num_frames - 1) {
      i0 = motion.num_frames - 1;
      a = 0.0;
    }
    const bool exact = a < 1e-9;
    for (int j = 0; j < j_count; ++j) {
      if (exact) {
        out.rotation(k, j) = motion.rotation(i0, j);
        out.translation(k, j) = motion.translation(i0, j);
      } else {
        out.rotation(k, j) =
            motion.rotation(i0, j).slerp(a, motion.rotation(i0 + 1, j)).normalized();
        out.translation(k, j) =
            (1.0 - a) * motion.translation(i0, j) + a * motion.translation(i0 + 1, j);
      }
    }
  }
  return out;
}

}  // namespace anyrig
