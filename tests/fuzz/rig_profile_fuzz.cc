// Rig profiles (configs/rigs/*.yaml) on arbitrary text: an error or a profile.
#include <cstdint>
#include <string>

#include "skeleton/rig_profile.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto profile = anyrig::ParseRigProfile(text, "fuzz.yaml");
  (void)profile;
  return 0;
}
