// Test helpers of tests/train: the real `anyrig` program (ANYRIG_BINARY) as a child process that
// a test runs to its end, or starts in the background, waits for and kills with SIGKILL midway.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <string>
#include <thread>

namespace anyrig::testing_support {

// Runs `anyrig ARGS` (shell-quoted, redirections included) to its end: its exit code, or -1
// when a signal ended it.
inline int RunAnyrigToEnd(const std::string& args) {
  const int status = std::system((std::string("'") + ANYRIG_BINARY + "' " + args).c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Starts `anyrig ARGS` (shell-quoted, redirections included) in the background.
inline pid_t StartAnyrig(const std::string& args) {
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string line = std::string("exec '") + ANYRIG_BINARY + "' " + args;
    execl("/bin/sh", "sh", "-c", line.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

// Kills `pid` with SIGKILL and waits for it.
inline void KillAndReap(pid_t pid) {
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
}

// Waits until `ready()` (true) or 120 s (false), then kills `pid` with SIGKILL. False too when
// the process ended before.
inline bool KillWhen(pid_t pid, const std::function<bool()>& ready) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  bool ok = false;
  while (std::chrono::steady_clock::now() < deadline) {
    if (ready()) {
      ok = true;
      break;
    }
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return false;  // ended before the kill
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  KillAndReap(pid);
  return ok;
}

// Waits up to `timeout` for `pid` to end: true, with its wait status in *status, or false while
// it still runs.
inline bool WaitForExit(pid_t pid, std::chrono::seconds timeout, int* status) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  pid_t done = 0;
  while (std::chrono::steady_clock::now() < deadline &&
         (done = waitpid(pid, status, WNOHANG)) == 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return done != 0;
}

}  // namespace anyrig::testing_support
