#pragma once
// A single-host launcher for integration tests: a resolved config in a fresh run directory, and
// the real cher-learner and cher-actor binaries started, killed and reaped as child processes.

#include <sys/types.h>

#include <map>
#include <string>
#include <vector>

#include "common/config/run_config.h"

namespace cher::testing {

/// One CSV file as rows of column → value.
using CsvRows = std::vector<std::map<std::string, std::string>>;

/// A small, fast point-maze config for integration tests: (64, 64) networks, short warm-ups,
/// frequent checkpoints, logs and evaluations, one learner thread. `extra` TOML is appended.
/// One thread because these runs last about a second on 2 CPUs: a 2-thread learner there takes
/// both from the actors still starting, and one of them joined 0.45 s late (8 chunks of 60).
std::string SmallPointMazeConfig(int64_t steps, uint64_t seed = 1, const std::string& extra = "");

/// Reads a CSV file with a header line; missing file → no rows.
CsvRows ReadCsv(const std::string& path);

/// A run of real processes in a temporary run directory.
class TestRun {
 public:
  /// Resolves `toml` (a config text; the environment comes from its [run] env) against the real
  /// environment and writes <tmp>/<run_id>/config.toml.
  explicit TestRun(const std::string& toml);
  ~TestRun();  // kills every child still running and removes the directory

  const std::string& run_dir() const { return run_dir_; }
  const config::RunConfig& config() const { return config_; }
  std::string config_path() const { return run_dir_ + "/config.toml"; }

  /// Starts a process by name: "learner", "actor0", "actor1", ..., "eval"; its stderr goes to
  /// logs/<name>.log. `extra` arguments are appended; `config` replaces the run's config file;
  /// `netns`, when given, is the network namespace it runs in (`ip netns exec`, which keeps the
  /// pid: Signal and Wait reach the program itself), a host of tests/net_hosts.sh.
  void Start(const std::string& name, const std::vector<std::string>& extra = {},
             const std::string& config = "", const std::string& netns = "");
  /// Starts any program (`args[0]` is its path) under `name`, like Start: its stderr goes to
  /// logs/<name>.log, and its stdout to `stdout_path` (or the same log when empty).
  void StartProgram(const std::string& name, const std::vector<std::string>& args,
                    const std::string& stdout_path = "");
  /// Sends `signal` to a running process.
  void Signal(const std::string& name, int signal);
  /// Waits up to `timeout_s` for a process to exit; returns its exit code (128 + signal when
  /// killed) or −1 on timeout.
  int Wait(const std::string& name, double timeout_s);
  /// Whether the process is still running.
  bool Running(const std::string& name);
  /// Waits until `predicate` holds or `timeout_s` passes; returns whether it held.
  template <typename Predicate>
  bool WaitFor(Predicate predicate, double timeout_s);
  /// The text of logs/<name>.log.
  std::string Log(const std::string& name) const;

 private:
  std::string root_, run_dir_;
  config::RunConfig config_;
  std::map<std::string, pid_t> pids_;
  std::map<std::string, int> exit_codes_;
};

/// Runs a shell command to its end and returns its standard output; `exit_code` receives its
/// exit status.
std::string RunCommand(const std::string& command, int* exit_code);

/// Sleeps briefly between polls.
void PollPause();

template <typename Predicate>
bool TestRun::WaitFor(Predicate predicate, double timeout_s) {
  for (double waited = 0; waited < timeout_s; waited += 0.05) {
    if (predicate()) return true;
    PollPause();
  }
  return predicate();
}

}  // namespace cher::testing
