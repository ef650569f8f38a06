// The model and checkpoint loaders (tokenizer and generator) on arbitrary bytes: each returns
// an error or a model whose tensors have the shapes its config implies (the loaders check
// that; a loaded model must also save and load again).
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "generator/model.h"
#include "tests/fuzz/fuzz_file.h"
#include "tokenizer/model.h"

namespace {

[[noreturn]] void Fail(const char* what, const std::string& detail = "") {
  std::fprintf(stderr, "model_fuzz: %s %s\n", what, detail.c_str());
  __builtin_trap();
}

// A model (or checkpoint) that loads must save and load again: once as a model, and as a
// checkpoint with its training state when it is one.
template <typename Load, typename Save>
void CheckLoader(const std::string& path, Load load, Save save) {
  auto model = load(path, nullptr);
  if (!model.ok()) return;
  const std::string again = path + ".again.h5";
  if (auto s = save(again, **model, nullptr); !s.ok()) Fail("save:", s.message());
  if (auto m = load(again, nullptr); !m.ok()) Fail("load again:", m.status().message());
  anyrig::tokenizer::TrainingState state;
  auto checkpoint = load(path, &state);
  if (checkpoint.ok()) {
    if (auto s = save(again, **checkpoint, &state); !s.ok()) Fail("save checkpoint:", s.message());
    anyrig::tokenizer::TrainingState state_again;
    auto c = load(again, &state_again);
    if (!c.ok()) Fail("load checkpoint again:", c.status().message());
    if (state_again.step != state.step) Fail("the step changed on the way");
  }
  std::remove(again.c_str());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const anyrig::fuzz::InputFile input(data, size, ".h5");
  if (!input.ok()) return 0;
  using namespace anyrig;
  CheckLoader(
      input.path(),
      [](const std::string& p, tokenizer::TrainingState* s) { return tokenizer::LoadTokenizerModel(p, s); },
      [](const std::string& p, const tokenizer::TokenizerModel& m, const tokenizer::TrainingState* s) {
        return tokenizer::SaveTokenizerModel(p, m, s);
      });
  CheckLoader(
      input.path(),
      [](const std::string& p, tokenizer::TrainingState* s) { return generator::LoadGeneratorModel(p, s); },
      [](const std::string& p, const generator::GeneratorModel& m, const tokenizer::TrainingState* s) {
        return generator::SaveGeneratorModel(p, m, s);
      });
  return 0;
}
