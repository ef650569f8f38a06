// Subcommands that need LibTorch (today `text`; later the models) live in a module,
// anyrig_torch.so, that the program loads only when one of them runs: loading LibTorch costs
// about 0.65 s and 160 MB at start-up, which `bvh`, `render` and `view` have no use for.
#pragma once

// The module's entry point: runs the subcommand named by argv[0]; returns the exit code.
#define ANYRIG_TORCH_COMMAND_SYMBOL "anyrig_torch_command"
extern "C" {
typedef int (*AnyrigTorchCommand)(int argc, const char* const* argv);
}
