#include "tests/common/transport/private_network.h"

#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>

namespace cher::transport::testing {

std::pair<int, std::string> InPrivateNetwork(int (*body)(FILE* report)) {
  int fds[2];
  if (pipe(fds) != 0) return {-1, "pipe failed"};
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    FILE* report = fdopen(fds[1], "w");
    if (unshare(CLONE_NEWNET) != 0) {
      std::fprintf(report, "unshare(CLONE_NEWNET) not permitted");
      std::fclose(report);
      _exit(kNoNamespace);
    }
    const int status = body(report);
    std::fclose(report);
    _exit(status);
  }
  close(fds[1]);
  std::string text;
  char buf[512];
  ssize_t n;
  while ((n = read(fds[0], buf, sizeof(buf))) > 0) text.append(buf, static_cast<size_t>(n));
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, text};
}

bool LoopbackMulticast(FILE* report) {
  if (std::system("ip link set lo up multicast on && ip route add 224.0.0.0/4 dev lo") == 0) {
    return true;
  }
  std::fprintf(report, "could not set up loopback multicast");
  return false;
}

std::string WireFaultCommand(const std::string& table, WireFault fault, int percent) {
  const std::string share =
      percent >= 100 ? "" : "numgen random mod 100 lt " + std::to_string(percent) + " ";
  const char* hook = fault == WireFault::kLoseArrivals ? "input" : "output";
  // a duplicate goes to the datagram's own group, out of loopback again
  const char* action = fault == WireFault::kDuplicateSends ? "dup to ip daddr device lo" : "drop";
  return "nft add table ip " + table + " && nft add chain ip " + table +
         " faults '{ type filter hook " + hook + " priority 0; }' && nft add rule ip " + table +
         " faults ip daddr 224.0.0.0/4 " + share + action;
}

std::string LiftWireFaultCommand(const std::string& table) {
  return "nft delete table ip " + table;
}

}  // namespace cher::transport::testing
