// Root travel for in-place locomotion loops (Quaternius creatures): their root never leaves
// the origin while the stance feet slide backward under it. Moving the root forward by the
// stance feet's slide, frame by frame, plants those feet and makes the clip travel the way a
// captured walk does, so models trained on it generate locomotion that moves over the ground.
#pragma once

#include "skeleton/skeleton.h"

namespace anyrig {

struct RootTravelOptions {
  // In place: the root's ground position stays within this many heights of its mean...
  double max_root_extent = 0.1;
  // ... while the stance feet slide at least this many heights per second (median over frames).
  double min_slide_speed = 0.15;
  // Leaf points (End Sites, joints without children) within this many heights of the lowest
  // one count as stance feet in a frame.
  double stance_band = 0.015;
};

// True when `motion` (canonical: Y up, height 1, ground y = 0) keeps its root in place while
// its stance feet slide: the in-place loop AddRootTravel is for.
bool IsInPlaceLocomotion(const Skeleton& canonical, const Motion& motion,
                         const RootTravelOptions& options = {});

// The motion with its root moved over the ground (x, z) at a constant velocity: the median
// backward slide of the stance feet (canonical loops face +Z), so they stay (nearly) planted. Heights, rotations and every
// other joint are unchanged.
Motion AddRootTravel(const Skeleton& canonical, const Motion& motion,
                     const RootTravelOptions& options = {});

}  // namespace anyrig
