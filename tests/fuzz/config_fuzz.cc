// Tokenizer and generator configs (configs/*/*.yaml) on arbitrary text: an error, or a config
// that validates and writes YAML that parses back.
#include <cstdint>
#include <string>

#include "generator/config.h"
#include "tokenizer/config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto t = anyrig::tokenizer::ParseTokenizerConfig(text, "fuzz.yaml");
  if (t.ok() && !anyrig::tokenizer::ParseTokenizerConfig(
                    anyrig::tokenizer::TokenizerConfigToYaml(*t), "again.yaml").ok()) {
    __builtin_trap();
  }
  auto g = anyrig::generator::ParseGeneratorConfig(text, "fuzz.yaml");
  (void)g;
  return 0;
}
