// The BVH reader on arbitrary bytes: an error or a file that writes and reads back.
#include <cstdint>
#include <string>

#include "skeleton/bvh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  anyrig::BvhReadOptions bounds;
  bounds.max_frames = 20000;  // a bounded fuzz run; the limits themselves are tested elsewhere
  auto bvh = anyrig::ReadBvhString(text, "fuzz.bvh", bounds);
  if (!bvh.ok()) return 0;
  const std::string written = anyrig::WriteBvhString(bvh->skeleton, bvh->motion);
  auto again = anyrig::ReadBvhString(written, "fuzz-written.bvh");
  if (!again.ok()) __builtin_trap();  // what we write we must read
  return 0;
}
