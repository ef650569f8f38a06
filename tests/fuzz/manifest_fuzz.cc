// Manifests (manifest.jsonl, captions.jsonl) on arbitrary text.
#include <cstdint>
#include <string>

#include "skeleton/manifest.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto entries = anyrig::ParseManifest(text, "fuzz.jsonl");
  (void)entries;
  return 0;
}
