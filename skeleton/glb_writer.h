// Writes a character back with its new motion: a copy of a binary glTF (.glb) with one more
// animation. Everything the file had stays as it was (meshes, skins, materials, images and the
// other animations keep their JSON entries and their bytes in the binary chunk); the new
// clip's keys are appended to the binary chunk, one accessor per track, linear
// interpolation, and name the file's own nodes (SceneNodeTracks of skeleton/scene_file.h).
//
//   auto tracks = SceneNodeTracks("Fox.glb", motion);
//   Status s = WriteGlbWithAnimation("Fox.glb", "out.glb", "a fox gallops", *tracks, 30);
#pragma once

#include <string>
#include <vector>

#include "skeleton/scene_file.h"
#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig {

// Errors name the file: not a glTF 2.0 binary, a damaged container, a track naming a node the
// file lacks, an animation of that name already there. The output is written atomically.
Status WriteGlbWithAnimation(const std::string& in_glb, const std::string& out_glb,
                             const std::string& animation_name,
                             const std::vector<NodeTrack>& tracks, double fps);

// Writes `motion` (on `skeleton`, the rig read from `rig_path`) to `out`: a .glb output is a
// copy of the .glb character `rig_path` with the motion added as the animation `name`; any
// other output is a BVH file. Errors: a .glb output from a rig that is not a .glb.
Status WriteMotionFile(const std::string& out, const std::string& rig_path, const Skeleton& skeleton,
                       const Motion& motion, const std::string& name);

}  // namespace anyrig
