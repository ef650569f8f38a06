// Characters as artists ship them: glTF (.glb, .gltf), FBX and COLLADA (.dae) files, a mesh
// skinned to an armature with its animation clips, read through assimp (Debian's
// libassimp-dev) into the same Skeleton and Motion as a BVH file.
//
//   auto scene = ReadSceneFile("Fox.glb");                  // armature, clips, mesh counts
//   auto clip = ReadMotionFile("Fox.glb", "Walk", &note);   // one clip as a BvhFile; BVH too
//
// The skeleton is the armature in its bind pose (the skin's inverse bind matrices; nodes no
// skin uses take their parent's bind frame and their own rest transform), as a BVH rig: rest
// rotations identity, each OFFSET the bind-pose position of the joint relative to its parent,
// in the scene's world frame (the file's axes and unit, the armature's object transform
// included). A clip samples each node's keys (positions and scales linearly, rotations by
// slerp) at a fixed rate and gives each joint the world rotation of its bone relative to the
// bind pose; joints whose translation moves get position channels. Leaf nodes under a bone
// ("Head_end") become End Sites.
#pragma once

#include <optional>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "skeleton/bvh.h"
#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig {

struct SceneClip {
  std::string name;    // the animation's name, armature prefix ("AnimalArmature|") removed
  double seconds = 0;  // its length
  double key_fps = 0;  // the rate its keys were written at (0: unknown)
};

struct SceneFile {
  Skeleton skeleton;              // bind pose, no motion
  std::vector<SceneClip> clips;   // in file order
  int meshes = 0, skinned_meshes = 0, materials = 0;
  std::optional<double> cm_per_unit;  // glTF: metres; FBX: its UnitScaleFactor
  std::string up_note;            // what the file says about its axes and unit, for `bvh info`
};

// True for the extensions ReadSceneFile takes (.glb .gltf .fbx .dae, any case).
bool IsSceneFile(const std::string& path);
// True for a binary glTF path (.glb, any case), the one kind of character file written back.
bool IsGlbFile(const std::string& path);

// Reads the armature and the list of clips. Errors name the file: unreadable or corrupt,
// no armature (a mesh without bones, a file without nodes that animate).
Result<SceneFile> ReadSceneFile(const std::string& path);

// Clip `clip` (by name, with or without the armature prefix; empty: the first) of a scene
// file, sampled at `fps` (<= 0: the clip's own key rate, else 30), as skeleton and motion. A
// BVH path is read as a BVH file (`clip` must then be empty). `chosen` (optional) gets a line
// saying which clip was taken and which others there are. Errors: an unknown clip (naming
// the clips there are), a file without clips.
Result<BvhFile> ReadMotionFile(const std::string& path, const std::string& clip = "",
                               std::string* chosen = nullptr, double fps = 0);

// A clip as keys of the file's own nodes, for writing it back into the file
// (skeleton/glb_writer.h): each joint's translation, rotation and scale relative to its parent
// node in the file, at every frame.
struct NodeTrack {
  std::string node;  // the node's name in the file
  std::vector<Eigen::Vector3d> translations, scales;
  std::vector<Eigen::Quaterniond> rotations;
};

// `motion`, on the skeleton ReadSceneFile gives for `path` (its joints in that order), as the
// tracks of the file's nodes. Errors: the motion does not fit that skeleton.
Result<std::vector<NodeTrack>> SceneNodeTracks(const std::string& path, const Motion& motion);

}  // namespace anyrig
