// Entry point of anyrig_torch.so (see app/torch_module.h). The module keeps its own command
// table, filled by the cmd_*.cc files linked into it.
#include <malloc.h>

#include <optional>
#include <iostream>
#include <string>
#include <vector>

#include "app/command.h"
#include "app/torch_module.h"

namespace anyrig::app {
std::map<std::string, CommandInfo>& CommandTable() {
  static std::map<std::string, CommandInfo> table;
  return table;
}
}  // namespace anyrig::app

extern "C" __attribute__((visibility("default"))) int anyrig_torch_command(int argc,
                                                                        const char* const* argv) {
  if (argc < 1) return 2;
  // Keep freed tensor memory in the process instead of returning it to the kernel: a training
  // step otherwise takes ~20-30k page faults for buffers it frees and reallocates, which
  // measured here cost more than the softmax backward itself. Only allocation changes.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 256 << 20);
  const std::vector<std::string> args(argv, argv + argc);
  const std::optional<int> code = anyrig::app::RunCommand(anyrig::app::CommandTable(), args);
  if (!code) {
    std::cerr << "anyrig: the LibTorch module has no subcommand '" << args[0] << "'\n";
    return 2;
  }
  return *code;
}
