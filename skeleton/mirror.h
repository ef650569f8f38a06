// Left/right mirroring of motion on a canonical rig (Y up, facing +Z, rest = reference pose,
// skeleton/canonical.h), and of the captions that name a side: the generator trains on both
// (a "left hand" caption then moves the left hand on either copy, which teaches sides).
#pragma once

#include <string>
#include <vector>

#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig {

// The mirror partner of every joint (itself on the midline), from the side pairs of its names
// (FindSidePairs). An error when the rig has no pair, or when the pairs do not make its tree
// left/right symmetric (a partner's parent must be the parent's partner).
Result<std::vector<int>> MirrorPartners(const Skeleton& canonical);

// `motion` reflected through the plane x = 0: each joint takes its partner's local rotation
// reflected (R -> M R M, M = diag(-1, 1, 1)) and, where its translation is animated, its
// partner's translation reflected; the root's path reflected. Joints whose translation is not
// animated keep their own offsets. Exact when the rig's rest pose is left/right symmetric.
Motion MirrorMotion(const Skeleton& canonical, const Motion& motion, const std::vector<int>& partners);

// The caption of the mirrored motion: left <-> right, clockwise <-> counterclockwise (whole
// words, case kept). Unchanged when it names no side.
std::string MirrorCaption(const std::string& caption);

}  // namespace anyrig
