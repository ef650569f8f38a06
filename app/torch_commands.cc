// The program's side of app/torch_module.h: registers the LibTorch subcommands and runs each
// through anyrig_torch.so, found next to the program, in ../lib/anyrig/, at the path in
// $ANYRIG_TORCH_MODULE, or in the build tree.
#include <dlfcn.h>
#include <limits.h>
#include <unistd.h>

#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "app/command.h"
#include "app/torch_module.h"

namespace anyrig::app {
namespace {

std::string ProgramDir() {
  char buffer[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", buffer, sizeof(buffer) - 1);
  if (n <= 0) return ".";
  const std::string path(buffer, n);
  return path.substr(0, path.rfind('/'));
}

// The module's entry point, or nullptr after printing where it looked and why it failed.
AnyrigTorchCommand LoadTorchModule() {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("ANYRIG_TORCH_MODULE"); env != nullptr && *env != '\0') {
    candidates.push_back(env);
  }
  const std::string dir = ProgramDir();
  candidates.push_back(dir + "/anyrig_torch.so");
  candidates.push_back(dir + "/../lib/anyrig/anyrig_torch.so");
  candidates.push_back(ANYRIG_TORCH_MODULE_BUILD_PATH);
  std::string tried;
  for (const std::string& path : candidates) {
    if (access(path.c_str(), R_OK) != 0) {
      tried += "\n  " + path;
      continue;
    }
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
      std::cerr << "anyrig: " << path << ": cannot load the LibTorch module: " << dlerror() << "\n";
      return nullptr;
    }
    auto entry = reinterpret_cast<AnyrigTorchCommand>(dlsym(handle, ANYRIG_TORCH_COMMAND_SYMBOL));
    if (entry == nullptr) std::cerr << "anyrig: " << path << ": no " ANYRIG_TORCH_COMMAND_SYMBOL "\n";
    return entry;
  }
  std::cerr << "anyrig: the LibTorch module anyrig_torch.so was not found; looked at:" << tried
            << "\n(set ANYRIG_TORCH_MODULE to its path)\n";
  return nullptr;
}

int RunInTorchModule(const std::vector<std::string>& args) {
  const AnyrigTorchCommand entry = LoadTorchModule();
  if (entry == nullptr) return 1;
  std::vector<const char*> argv;
  for (const std::string& a : args) argv.push_back(a.c_str());
  return entry(static_cast<int>(argv.size()), argv.data());
}

const CommandRegistration kText{"text", "sentence encoder: embed text, token ids, similarity",
                                RunInTorchModule};
const CommandRegistration kTrain{"train", "train the tokenizer or the generator",
                                 RunInTorchModule};
const CommandRegistration kFineTune{"finetune", "tune the tokenizer or the generator on a new rig",
                                    RunInTorchModule};
const CommandRegistration kModel{"model", "model sizes: parameters, GFLOP per window",
                                 RunInTorchModule};
const CommandRegistration kTokenize{"tokenize", "BVH clip(s) -> 6 layers of motion tokens (HDF5)",
                                    RunInTorchModule};
const CommandRegistration kDetokenize{"detokenize", "motion tokens -> BVH on any rig",
                                      RunInTorchModule};
const CommandRegistration kReconstruct{"reconstruct", "BVH -> tokens -> BVH on the same rig",
                                       RunInTorchModule};
const CommandRegistration kRetarget{"retarget", "motion of one rig onto another (any species)",
                                    RunInTorchModule};
const CommandRegistration kEval{"eval", "tokenizer metrics; generator probes and speed",
                                RunInTorchModule};
const CommandRegistration kGenerate{"generate", "text -> motion on any rig (\"a fox gallops\")",
                                    RunInTorchModule};
const CommandRegistration kBench{"bench", "training and tokenization throughput", RunInTorchModule};

}  // namespace
}  // namespace anyrig::app
