// The character-file reader (assimp underneath) on arbitrary bytes, as a .glb when they start
// like one and as a .gltf otherwise: an error or a skeleton and clip; a .glb that reads also
// takes its first clip written back into it.
#include <cstdint>
#include <cstring>
#include <string>

#include "skeleton/glb_writer.h"
#include "skeleton/scene_file.h"
#include "tests/fuzz/fuzz_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const bool binary = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
  anyrig::fuzz::InputFile in(data, size, binary ? ".glb" : ".gltf");
  if (!in.ok()) return 0;
  auto clip = anyrig::ReadMotionFile(in.path());
  if (!clip.ok() || !binary || clip->motion.num_frames == 0 || clip->motion.num_frames > 2000) return 0;
  auto tracks = anyrig::SceneNodeTracks(in.path(), clip->motion);
  if (!tracks.ok()) return 0;
  const std::string out = in.path() + ".out.glb";
  if (anyrig::WriteGlbWithAnimation(in.path(), out, "fuzz", *tracks, clip->motion.fps).ok()) {
    auto again = anyrig::ReadSceneFile(out);
    std::remove(out.c_str());
    if (!again.ok()) __builtin_trap();  // what we write we must read
  }
  return 0;
}
