// `anyrig view`: one self-contained HTML page that plays motions in the browser with three.js
// (orbit controls, play/pause, timeline, speed), opened from disk with no server or network.
//
// The page draws its own sticks from positions computed here by forward kinematics (embedded
// as JSON) rather than handing BVH text to three.js's BVHLoader: the loader adds position
// channels to OFFSETs (Bandai files would show doubled bones), accepts one root only and
// trusts `Frames:`; with our FK every rig shows exactly as `anyrig render` draws it.
#pragma once

#include <string>
#include <vector>

#include "render/renderer.h"
#include "skeleton/status.h"

namespace anyrig::render {

struct ViewerOptions {
  double max_fps = 30.0;  // positions are sampled at min(clip fps, max_fps)
  int first_frame = 0;    // source frames [first_frame, end_frame) of every clip
  int end_frame = -1;
  UpAxis up = UpAxis::kAuto;
  std::string title;     // empty: the first clip's caption
  std::string three_js;  // the three.js bundle to inline; empty: DefaultThreeBundlePath()
};

// $ANYRIG_THREE_JS when set, else <source dir>/third_party/npm/anyrig-three.js (made by
// scripts/prepare-viewer.sh).
std::string DefaultThreeBundlePath();

// The page's data for one clip, as JSON (exposed for tests).
Result<std::string> ViewerClipJson(const RenderClip& clip, const ViewerOptions& options);

Result<std::string> BuildViewerPage(const std::vector<RenderClip>& clips,
                                    const ViewerOptions& options);
// Writes the page atomically.
Status WriteViewerPage(const std::vector<RenderClip>& clips, const ViewerOptions& options,
                       const std::string& path);

}  // namespace anyrig::render
