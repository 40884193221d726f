#pragma once
/// @file
/// `cher-coordinator train`: one run — configuration, run directory, a port of its own, the
/// learner, the training actors and the eval actor under supervision, live progress, then
/// summary.json and a report (DESIGN.md §1, §4, §5).

#include <iosfwd>
#include <optional>
#include <string>

#include "coordinator/port_lock.h"
#include "coordinator/run_children.h"
#include "coordinator/run_setup.h"

namespace cher::coordinator {

/// How `train` runs, besides what to train.
struct TrainOptions {
  std::string out = "runs";     ///< parent of the run directory
  std::string resume_dir;       ///< continue this run directory instead of making one
  std::string run_id;           ///< use this run id (a sweep chooses it); empty: a fresh one
  std::string transfer_worker;  ///< a checkpoint whose worker the learner starts from
  bool log = false;             ///< record the bus with lcm-logger into log.lcm
  int max_restarts = kDefaultMaxRestarts;  ///< restarts per process after abnormal exits
  std::string bin_dir;  ///< where cher-learner and cher-actor are; empty: beside this exe
  std::string lcm_logger = "/usr/bin/lcm-logger";
  std::string port_lock_dir = kPortLockDir;
  int port_range = 200;  ///< ports tried from the config's port upwards
  /// Stop early once an evaluation reaches this success rate (quickstart).
  std::optional<double> stop_at_eval_success;
  bool report = true;        ///< draw the report at the end
  double progress_s = 0;     ///< progress cadence; 0: 1 s on a terminal, 30 s otherwise
  bool terminal = false;     ///< progress as one updating line (stderr is a terminal)
  double actor_exit_s = 30;  ///< after the learner finished, how long actors may take to stop
  double stop_grace_s = 10;  ///< SIGTERM → SIGKILL grace when stopping
  /// Runs sharing this machine's CPUs at once (a sweep's --max-parallel): learner.threads =
  /// "auto" divides the CPUs among them.
  int concurrent_runs = 1;
};

/// What a train call ended with.
struct TrainResult {
  int exit_code = 1;    ///< 0 finished, 1 failed or interrupted, 2 bad arguments or config
  std::string run_dir;  ///< empty when no run directory was made
};

/// Runs `train`. Prints the run directory first (to `out`), progress and events to `err`.
/// Never throws: errors are printed and turned into the exit code.
TrainResult Train(const TrainRequest& request, const TrainOptions& options,
                  const SpecProvider& specs, std::ostream& out, std::ostream& err);

/// The stop reason of a run whose learner exited 0, from the last "finishing: …" line of its log
/// (logs/learner.log): "steps reached" for its step budget, else the learner's own reason (an
/// evaluation that reached eval.stop_success); "steps reached" where the log names none.
std::string FinishedLearnersStopReason(const std::string& learner_log);

/// The directory holding this executable.
std::string ExecutableDirectory();

/// Set by SIGINT/SIGTERM while Train runs; Train stops the run when it sees it.
bool StopRequested();

}  // namespace cher::coordinator
