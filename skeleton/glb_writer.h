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
#include "skeleton/status.h"

namespace anyrig {

// Errors name the file: not a glTF 2.0 binary, a damaged container, a track naming a node the
// file lacks, an animation of that name already there. The output is written atomically.
Status WriteGlbWithAnimation(const std::string& in_glb, const std::string& out_glb,
                             const std::string& animation_name,
                             const std::vector<NodeTrack>& tracks, double fps);

}  // namespace anyrig
