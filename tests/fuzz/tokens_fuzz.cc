// The tokens-file reader on arbitrary bytes: an error, or a file whose every clip has a
// [T', layers] int32 tokens tensor with ids inside the codebook, that writes and reads back.
#include <cstdint>
#include <cstdio>
#include <string>

#include "pipeline/tokens_file.h"
#include "tests/fuzz/fuzz_file.h"

namespace {

[[noreturn]] void Fail(const char* what, const std::string& detail = "") {
  std::fprintf(stderr, "tokens_fuzz: %s %s\n", what, detail.c_str());
  __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const anyrig::fuzz::InputFile input(data, size, ".h5");
  if (!input.ok()) return 0;
  auto file = anyrig::pipeline::ReadTokensFile(input.path());
  if (!file.ok()) return 0;
  for (const auto& clip : file->clips) {
    if (clip.tokens.dim() != 2 || clip.tokens.size(1) != file->layers ||
        clip.tokens.scalar_type() != torch::kInt32) {
      Fail("a clip's tokens are not [T', layers] int32:", clip.name);
    }
    if (clip.tokens.numel() > 0 && (clip.tokens.min().item<int>() < 0 ||
                                    clip.tokens.max().item<int>() >= file->codebook_size)) {
      Fail("token ids outside the codebook:", clip.name);
    }
  }
  const std::string again = input.path() + ".again.h5";
  if (auto s = anyrig::pipeline::WriteTokensFile(again, *file); !s.ok()) Fail("write:", s.message());
  if (auto r = anyrig::pipeline::ReadTokensFile(again); !r.ok()) Fail("read back:", r.status().message());
  std::remove(again.c_str());
  return 0;
}
