#pragma once
// Tests coordinator/ with the real cher-learner and cher-actor (shared helpers): the coordinator
// started inside a private network namespace, so LCM traffic never leaves it.

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/coordinator/test_support.h"

namespace cher::coordinator::testing {

inline const std::filesystem::path kBin = CHER_BINARY_DIR "/bin";

#define SKIP_WITHOUT_RUNTIME()                                                       \
  if (!std::filesystem::exists(cher::coordinator::testing::kBin / "cher-learner") || \
      !std::filesystem::exists(cher::coordinator::testing::kBin / "cher-actor")) {   \
    GTEST_SKIP() << "waits for the runtime: cher-learner is not built";              \
  }

/// `command` in a private network namespace with loopback multicast, as DESIGN.md §2 asks.
inline std::string InNetns(const std::string& command) {
  return "unshare -n sh -c 'ip link set lo up multicast on && ip route add 224.0.0.0/4 dev lo && "
         "exec " +
         command + "'";
}

/// Starts `command` in the namespace, its output into `log`; the returned pid is the command
/// itself (unshare and sh exec in place).
inline pid_t Launch(const std::string& command, const std::filesystem::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const std::string line = InNetns(command) + " > '" + log.string() + "' 2>&1";
    ::execl("/bin/sh", "sh", "-c", ("exec " + line).c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

/// Its exit code, or −1 (killed) when it outlived `timeout_s`.
inline int WaitExit(pid_t pid, double timeout_s) {
  int status = 0;
  const bool done = WaitUntil([&] { return ::waitpid(pid, &status, WNOHANG) == pid; }, timeout_s);
  if (!done) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
    return -1;
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// The pid of `run`'s child `name` while pids.json says it runs, else 0.
inline pid_t RunningPid(const std::filesystem::path& run, const std::string& name) {
  try {
    const nlohmann::json pids = nlohmann::json::parse(ReadFile(run / "pids.json"));
    for (const nlohmann::json& p : pids["processes"]) {
      if (p["name"] == name && p["running"]) return p["pid"];
    }
  } catch (const nlohmann::json::exception&) {
  }
  return 0;
}

}  // namespace cher::coordinator::testing
