// BVH reading and writing for any hierarchy (see DESIGN.md section 2 for the format facts).
#pragma once

#include <string>
#include <vector>

#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig {

struct BvhReadOptions {
  // Joints beyond this are an error (guards against hostile files; real rigs have < 1000).
  int max_joints = 4096;
  // Hierarchy nesting beyond this is an error (parsing is iterative; this bounds memory).
  int max_depth = 1024;
  // Frames read beyond this are an error (a 64-frame window model needs far less).
  long max_frames = 2'000'000;
  // When false, only the hierarchy is read (motion stays empty); for `--rig` files.
  bool read_motion = true;
  // ReadBvhFile refuses larger files (0: no limit); the corpus's largest is a few MB.
  long long max_file_bytes = 1LL << 30;
};

// What a BVH file holds. `warnings` lists tolerated quirks (e.g. a Frames: count one lower
// than the frame lines present), each naming the file and line.
struct BvhFile {
  Skeleton skeleton;
  Motion motion;                       // num_frames may be 0: a rig without motion
  std::vector<std::string> warnings;
};

// Reading follows Blender where tools disagree: position channels replace the OFFSET
// components they name; every frame line present is read whatever `Frames:` says (a
// mismatch is a warning). Errors name the file, the line and what was expected: truncation,
// unbalanced braces, a bad channel list, a frame with the wrong count of numbers, NaN/inf or
// a non-number, Frame Time <= 0, duplicate joint names, a second ROOT, binary data, and
// exceeding max_joints / max_depth / max_frames / max_file_bytes.
Result<BvhFile> ReadBvhFile(const std::string& path, const BvhReadOptions& options = {});
// `name` is used in error messages in place of a path.
Result<BvhFile> ReadBvhString(const std::string& text, const std::string& name,
                              const BvhReadOptions& options = {});

struct BvhWriteOptions {
  // Keep the source layout exactly (names, channel lists, OFFSETs). When false, write the
  // portable layout: unique names, position channels only where translation is animated
  // (with a zero OFFSET there), which Blender and three.js read alike.
  bool keep_layout = true;
  // Rotation order for every joint, e.g. "ZYX"; empty keeps each joint's own order.
  std::string euler_order;
  // Significant digits. 7 keeps world positions within 1e-6 of the rig size on the corpus;
  // 6 loses up to 1e-5 where angles are re-wrapped into the canonical Euler range.
  int precision = 7;
};

// Writes to a temporary file next to `path` and renames it, so a failure never leaves a
// half-written file.
Status WriteBvhFile(const std::string& path, const Skeleton& skeleton, const Motion& motion,
                    const BvhWriteOptions& options = {});
std::string WriteBvhString(const Skeleton& skeleton, const Motion& motion,
                           const BvhWriteOptions& options = {});

}  // namespace anyrig
