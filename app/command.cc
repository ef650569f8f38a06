#include "app/command.h"

#include <exception>
#include <iostream>

namespace anyrig::app {

std::optional<int> RunCommand(const std::map<std::string, CommandInfo>& table,
                              const std::vector<std::string>& args) {
  if (args.empty()) return std::nullopt;
  auto it = table.find(args[0]);
  if (it == table.end()) return std::nullopt;
  try {
    return it->second.handler(args);
  } catch (const std::exception& e) {
    // User errors are reported by the handlers as Status messages; this is a bug.
    std::cerr << "anyrig " << args[0] << ": internal error: " << e.what() << "\n";
    return 70;
  }
}

}  // namespace anyrig::app
