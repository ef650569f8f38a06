// Subcommand registry of the `anyrig` program. Each app/cmd_*.cc registers itself:
//   static const anyrig::app::CommandRegistration kBvh{"bvh", "read, convert and describe BVH files", RunBvh};
// The handler gets argv starting at the subcommand name and returns the process exit code.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

namespace anyrig::app {

using CommandHandler = std::function<int(const std::vector<std::string>& args)>;

struct CommandInfo {
  std::string summary;
  CommandHandler handler;
};

std::map<std::string, CommandInfo>& CommandTable();

struct CommandRegistration {
  CommandRegistration(const std::string& name, const std::string& summary, CommandHandler handler) {
    CommandTable()[name] = CommandInfo{summary, std::move(handler)};
  }
};

}  // namespace anyrig::app
