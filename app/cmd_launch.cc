// `anyrig launch --nproc N -- anyrig train ...`: N data-parallel processes on this machine,
// as torchrun starts them: each gets WORLD_SIZE, RANK, LOCAL_RANK, MASTER_ADDR and MASTER_PORT
// (train/distributed.h reads them). When one exits with an error the others are stopped, and
// the launcher exits with the first failure's code.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <climits>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "app/cli_args.h"
#include "app/command.h"

namespace anyrig::app {
namespace {

constexpr int kExitUsage = 2;

int Usage(std::ostream& out, int code) {
  out << "usage: anyrig launch --nproc N [--master-port P] -- anyrig train|finetune ...\n"
         "  runs N ranks of a training on this machine (one LibTorch thread each is a good\n"
         "  start: add --threads 1 to the command). Port: a free one unless given.\n";
  return code;
}

// A port nobody listens on right now (the kernel's choice for port 0).
int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return 29500;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  int port = 29500;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  close(fd);
  return port;
}

std::string SelfPath() {
  char buffer[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", buffer, sizeof(buffer) - 1);
  return n > 0 ? std::string(buffer, n) : "anyrig";
}

int RunLaunch(const std::vector<std::string>& args) {
  int nproc = 0, port = 0;
  size_t i = 1;
  for (; i < args.size() && args[i] != "--"; ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") return Usage(std::cout, 0);
    if ((a == "--nproc" || a == "--master-port") && i + 1 < args.size()) {
      const bool ok = a == "--nproc" ? ParseInteger(args[i + 1], 1, 256, &nproc)
                                     : ParseInteger(args[i + 1], 1, 65535, &port);
      if (!ok) {
        std::cerr << "anyrig launch: " << a << " got '" << args[i + 1] << "'\n";
        return kExitUsage;
      }
      ++i;
      continue;
    }
    std::cerr << "anyrig launch: unknown option '" << a << "'\n";
    return Usage(std::cerr, kExitUsage);
  }
  if (nproc == 0 || i + 1 >= args.size()) return Usage(std::cerr, kExitUsage);
  std::vector<std::string> command(args.begin() + static_cast<long>(i) + 1, args.end());
  if (command[0] == "anyrig") command[0] = SelfPath();
  if (port == 0) port = FreePort();

  std::vector<pid_t> children;
  for (int rank = 0; rank < nproc; ++rank) {
    const pid_t pid = fork();
    if (pid < 0) {
      std::cerr << "anyrig launch: cannot start rank " << rank << "\n";
      for (pid_t c : children) kill(c, SIGTERM);
      return 1;
    }
    if (pid == 0) {
      setenv("WORLD_SIZE", std::to_string(nproc).c_str(), 1);
      setenv("RANK", std::to_string(rank).c_str(), 1);
      setenv("LOCAL_RANK", std::to_string(rank).c_str(), 1);
      setenv("MASTER_ADDR", "127.0.0.1", 1);
      setenv("MASTER_PORT", std::to_string(port).c_str(), 1);
      std::vector<char*> argv;
      for (std::string& c : command) argv.push_back(c.data());
      argv.push_back(nullptr);
      execvp(argv[0], argv.data());
      std::cerr << "anyrig launch: cannot run " << command[0] << "\n";
      _exit(127);
    }
    children.push_back(pid);
  }
  int first_failure = 0;
  size_t running = children.size();
  while (running > 0) {
    int status = 0;
    const pid_t done = wait(&status);
    if (done < 0) break;
    --running;
    int rank = 0;
    while (rank < nproc && children[rank] != done) ++rank;
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (code != 0 && first_failure == 0) {
      first_failure = code;
      std::cerr << "anyrig launch: rank " << rank
                << (WIFEXITED(status) ? " exited with code " + std::to_string(code)
                                      : " was killed by signal " + std::to_string(WTERMSIG(status)))
                << "; stopping the other ranks\n";
      for (int r = 0; r < nproc; ++r) {
        if (children[r] != done) kill(children[r], SIGTERM);
      }
    }
  }
  return first_failure;
}

const CommandRegistration kLaunch{"launch", "run N data-parallel training processes here",
                                  RunLaunch};

}  // namespace
}  // namespace anyrig::app
