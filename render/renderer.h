// Stick-figure rendering of one or more motions: bones as lines, joints as dots, a floor grid,
// the character's shadow and root trail, a camera that follows each character and frames rigs
// of any size and shape; several clips become side-by-side panels. Output: a video (.mp4,
// .gif through ffmpeg) or a PNG contact sheet of evenly spaced frames (one row per clip).
#pragma once

#include <string>
#include <vector>

#include "render/image.h"
#include "render/stick_figure.h"
#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig::render {

// Camera directions, relative to the way each character faces (see StickFigure::facing):
// kAuto a three-quarter view from above, kFront at its face, kSide from its left, kTop above.
enum class View { kAuto, kFront, kSide, kTop };

Result<View> ParseView(const std::string& text);      // "auto", "front", "side", "top"
Result<UpAxis> ParseUpAxis(const std::string& text);  // "auto", "y", "z"
// "WxH" with 16 <= W, H <= 8192.
Status ParseSize(const std::string& text, int* width, int* height);
// "a:b" (frames a..b-1), "a:" or ":b"; *end is -1 for open ranges.
Status ParseFrameRange(const std::string& text, int* first, int* end);
// A frame rate in (0, 240] for `option` (named in the error).
Result<double> ParseFps(const std::string& text, const std::string& option = "--fps");

struct RenderClip {
  std::string label;    // shown on the panel, e.g. the file name
  std::string caption;  // shown as the title when RenderOptions::title is empty
  Skeleton skeleton;
  Motion motion;
};

// Reads each BVH file as a clip: its label (labels[i], else the file name) and its manifest
// caption. More labels than files is an error; so is a file that does not read.
Result<std::vector<RenderClip>> LoadClips(const std::vector<std::string>& paths,
                                          const std::vector<std::string>& labels);

struct RenderOptions {
  int width = 0;  // whole image; 0: 640x360 for video, 220 px square cells for sheets
  int height = 0;
  double fps = 0.0;     // video frames per second; 0: the fastest clip's, at most 30
  int first_frame = 0;  // source frames [first_frame, end_frame) of every clip
  int end_frame = -1;   // -1: to each clip's last frame
  View view = View::kAuto;
  UpAxis up = UpAxis::kAuto;
  std::string title;     // empty: the first clip's caption
  int sheet_frames = 6;  // contact sheet: frames per clip, evenly spaced
};

// Contact sheet: one row per clip, `sheet_frames` cells each.
Result<Image> RenderContactSheet(const std::vector<RenderClip>& clips,
                                 const RenderOptions& options);

// One video frame at `seconds` from the start of the range (panels side by side).
Result<Image> RenderFrame(const std::vector<RenderClip>& clips, const RenderOptions& options,
                          double seconds);

struct RenderStats {
  int frames = 0;
  double seconds = 0.0;  // wall time of the whole render, encoding included
};

// .png: contact sheet; .mp4 / .gif: video. The file appears only when complete.
Status RenderToFile(const std::vector<RenderClip>& clips, const RenderOptions& options,
                    const std::string& path, RenderStats* stats = nullptr);

}  // namespace anyrig::render
