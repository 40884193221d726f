#pragma once
/// @file
/// Starting and supervising child processes: a run's processes (DESIGN.md §1), a sweep's runs,
/// a benchmark's programs. Every child is started as run_program.h starts a program (an argument
/// vector, never a shell; it dies with its parent, PR_SET_PDEATHSIG), writes its output to its
/// own log file, and is restarted when it dies abnormally, up to a limit; each start is a new
/// incarnation.

#include <sys/types.h>

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/util/run_program.h"

namespace cher {

/// One supervised process.
struct ChildSpec {
  std::string name;               ///< "learner", "actor-0", "eval", "logger"
  std::vector<std::string> argv;  ///< program (a path) and arguments of the first start
  /// Instead of a program: a function the forked child runs, exiting with what it returns (1
  /// when it throws). Only from a single-threaded parent, since the child continues from a
  /// copy of it: a sweep forks its runs' `train` this way, in the binary the user started.
  std::function<int()> body;
  /// Arguments of a restart (called at restart time, e.g. to add --resume once a checkpoint
  /// exists); empty means `argv` again.
  std::function<std::vector<std::string>()> restart_argv;
  std::string log_path;  ///< standard output and error are appended here
  int max_restarts = 0;  ///< restarts allowed after abnormal exits
  /// Exit codes that are final (no restart), besides 0: e.g. 2 (bad arguments).
  std::vector<int> final_exit_codes = {2};
  /// The program unblocks SIGINT, SIGTERM and SIGHUP once its handlers are in place (every cher
  /// process does, in util::OnStopSignal): they are blocked from fork until then, so a stop that
  /// comes while the child still starts (its libraries load, its config is read) is handled, not
  /// fatal. Leave it false for other programs, which would keep them blocked.
  bool unblocks_stop_signals = false;
};

/// How a child stands.
enum class ChildState {
  kRunning,
  kFinished,  ///< exited 0
  kFailed,    ///< exited abnormally with no restart left (or with a final exit code)
  kStopped,   ///< ended by Stop()
};

/// What the supervisor knows about one child.
struct ChildStatus {
  std::string name;
  ChildState state = ChildState::kRunning;
  pid_t pid = 0;               ///< current (or last) process id
  int starts = 0;              ///< incarnations started
  int restarts = 0;            ///< of them, restarts
  int last_status = 0;         ///< raw wait status of the last exit
  long peak_rss_kb = 0;        ///< largest ru_maxrss over all incarnations
  double started_at_s = 0;     ///< monotonic time of the current start
  std::string last_exit_text;  ///< "exit 1", "signal 9", ...
};

/// Something that happened during Poll().
struct ChildEvent {
  std::string name;
  std::string what;  ///< "exited 0", "killed by signal 9, restarted (2 of 5)", ...
  bool restarted = false;
};

/// Starts and supervises children. Call from one thread only: PR_SET_PDEATHSIG fires when the
/// thread that forked the child ends.
class Supervisor {
 public:
  Supervisor() = default;
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;
  /// Kills (SIGKILL) and reaps every child still running.
  ~Supervisor();

  /// Starts `spec`. @throws cher::Error when fork fails, the name is taken, or it has neither a
  /// program nor a body.
  void Start(ChildSpec spec);

  /// Reaps children that exited, restarting those that may be restarted. Never blocks.
  std::vector<ChildEvent> Poll();

  /// Sends `signal` to child `name` if it runs. @returns whether it was sent.
  bool Signal(const std::string& name, int signal);

  /// Ends child `name`: SIGTERM (or `signal`), then SIGKILL after `grace_s`; no restart.
  void Stop(const std::string& name, double grace_s, int signal = 15);

  /// Ends every child as Stop() does, all at once.
  void StopAll(double grace_s, int signal = 15);

  /// Waits up to `timeout_s` for the running children whose names satisfy `which` to exit by
  /// themselves, polling (and restarting) meanwhile. @returns whether none of them runs.
  bool WaitFor(const std::function<bool(const std::string&)>& which, double timeout_s);

  /// The status of child `name`. @throws cher::Error for an unknown name.
  const ChildStatus& status(const std::string& name) const;
  /// All children, in start order.
  std::vector<ChildStatus> statuses() const;
  /// Whether any child is running.
  bool AnyRunning() const;

  /// Starts `spec` and waits for its end (no timeout), polling the other children meanwhile.
  /// @returns its exit code, or 128 + the signal that ended it.
  int Run(ChildSpec spec);

 private:
  struct Child {
    ChildSpec spec;
    ChildStatus status;
    bool stopping = false;
  };

  void Spawn(Child* child, const std::vector<std::string>& argv);
  // reaps one child if it exited; returns the event, if any
  std::optional<ChildEvent> Reap(Child* child, bool block);

  std::vector<Child> children_;
};

/// Seconds on the monotonic clock.
double MonotonicSeconds();

}  // namespace cher
