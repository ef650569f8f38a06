// anyrig: one program, one subcommand per feature (`anyrig SUBCOMMAND --help`).
#include <exception>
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
  auto& table = anyrig::app::CommandTable();
  auto it = table.find(args[0]);
  if (it == table.end()) {
    std::cerr << "anyrig: unknown subcommand '" << args[0] << "'\n\n";
    PrintUsage(std::cerr);
    return 2;
  }
  try {
    return it->second.handler(args);
  } catch (const std::exception& e) {
    // Only bugs reach here: user errors are reported by the handlers as Status messages.
    std::cerr << "anyrig " << args[0] << ": internal error: " << e.what() << "\n";
    return 70;
  }
}
