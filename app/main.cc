// anyrig: one program, one subcommand per feature (`anyrig SUBCOMMAND --help`).
#include <optional>
#include <iostream>
#include <string>
#include <vector>

#include "app/command.h"

namespace anyrig::app {
std::map<std::string, CommandInfo>& CommandTable() {
  static std::map<std::string, CommandInfo> table;
  return table;
}
}  // namespace anyrig::app

namespace {
void PrintUsage(std::ostream& out) {
  out << "anyrig: text-to-motion for any skeleton\n\nusage: anyrig SUBCOMMAND [options]\n\nsubcommands:\n";
  for (const auto& [name, info] : anyrig::app::CommandTable()) {
    out << "  " << name << std::string(name.size() < 10 ? 10 - name.size() : 1, ' ') << info.summary << "\n";
  }
  out << "\nRun 'anyrig SUBCOMMAND --help' for the options of one subcommand.\n";
}
}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    PrintUsage(args.empty() ? std::cerr : std::cout);
    return args.empty() ? 2 : 0;
  }
  const std::optional<int> code = anyrig::app::RunCommand(anyrig::app::CommandTable(), args);
  if (!code) {
    std::cerr << "anyrig: unknown subcommand '" << args[0] << "'\n\n";
    PrintUsage(std::cerr);
    return 2;
  }
  return *code;
}
