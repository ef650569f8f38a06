// Test helper: runs the real `anyrig` program (ANYRIG_BINARY) and captures what it printed.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>

namespace anyrig::testing_support {

struct RunResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

inline std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Runs `anyrig QUOTED_ARGS` (already quoted for the shell); stdout and stderr pass through
// files in `scratch_dir`, which are removed again.
inline RunResult RunAnyrig(const std::string& quoted_args, const std::string& scratch_dir) {
  const std::string out = scratch_dir + "/.stdout", err = scratch_dir + "/.stderr";
  const std::string command = std::string("'") + ANYRIG_BINARY + "' " + quoted_args + " >'" +
                              out + "' 2>'" + err + "'";
  const int status = std::system(command.c_str());
  RunResult r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, Slurp(out), Slurp(err)};
  std::remove(out.c_str());
  std::remove(err.c_str());
  return r;
}

}  // namespace anyrig::testing_support
