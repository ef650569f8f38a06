// Joint-description overrides (anyrig bvh describe -o) on arbitrary text.
#include <cstdint>
#include <string>

#include "skeleton/describer.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto overrides = anyrig::ReadDescriptionOverridesString(text, "fuzz.yaml");
  (void)overrides;
  return 0;
}
