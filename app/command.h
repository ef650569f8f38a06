// Subcommand registry of the `anyrig` program. Each app/cmd_*.cc registers itself:
//   static const anyrig::app::CommandRegistration kBvh{"bvh", "read, convert and describe BVH files", RunBvh};
// The handler gets argv starting at the subcommand name and returns the process exit code.
#pragma once

#include <functional>
#include <map>
#include <optional>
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

// Runs the subcommand args[0] of `table`: its exit code, 70 (after a message) when it throws,
// which only bugs do, or nullopt when `table` has no such subcommand.
std::optional<int> RunCommand(const std::map<std::string, CommandInfo>& table,
                              const std::vector<std::string>& args);

}  // namespace anyrig::app
