#pragma once
/// @file
/// The files of a run directory (DESIGN.md §5) as the coordinator reads and writes them:
/// progress and evaluation tails, pids.json (which processes run where), summary.json (final
/// figures; its presence marks a finished run).

#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

#include "common/config/run_config.h"
#include "common/util/atomic_file.h"
#include "common/util/supervisor.h"

namespace cher::coordinator {

/// One process recorded in pids.json.
struct ProcessEntry {
  std::string name;
  pid_t pid = 0;
  bool alive = false;  ///< checked when read: same host and the pid exists
};

/// What a run directory says about its run right now.
struct RunSnapshot {
  std::string dir;
  std::string run_id;
  std::string env;
  std::string algo;
  uint64_t seed = 0;
  int64_t target_steps = 0;
  std::optional<double> fixed_lambda;  ///< cher with fixed λ
  std::optional<double> delta;         ///< cher with dynamic λ
  std::optional<double> coop_ratio;
  bool finished = false;  ///< summary.json exists
  std::optional<double> steps;
  std::optional<double> steps_per_s;
  std::optional<double> return_mean100;
  std::optional<double> lambda;
  std::optional<double> eval_success;  ///< newest eval.csv row
  std::optional<double> eval_return;
  std::optional<double> wall_s;  ///< from summary.json, else pids.json
  std::string host;              ///< where the coordinator runs (pids.json)
  pid_t coordinator_pid = 0;
  bool coordinator_alive = false;
  std::string stop_reason;  ///< pids.json's, once a coordinator stopped the run
  int port = 0;
  std::vector<ProcessEntry> processes;
  /// Cooperation settings outside the paper's grids (config::PaperRangeNotes).
  std::vector<std::string> notes;
  bool has_success = true;  ///< the task defines success (EnvSpec::has_success)
  /// The task's evaluation targets (EnvSpec::eval_targets); eval.csv has success_t<i> for each.
  std::vector<std::vector<double>> eval_targets;
  /// The newest eval.csv row's eval extras (EnvSpec::eval_extras), in the task's order.
  std::vector<std::pair<std::string, std::optional<double>>> eval_extras;
  /// Why the run counts as diverged (a non-finite loss or value in progress.csv, or a finished
  /// run without an evaluation though evaluation was on); empty when it did not.
  std::string diverged;

  /// Seconds left at the current rate, when known.
  std::optional<double> eta_s() const;
};

/// Whether `dir` holds a run (a config.toml).
bool IsRunDir(const std::string& dir);

/// `dir` itself when it is a run directory, else its immediate subdirectories that are, sorted.
std::vector<std::string> FindRunDirs(const std::string& dir);

/// Reads what `dir` holds. @throws cher::Error when its config.toml is unreadable.
RunSnapshot ReadRunSnapshot(const std::string& dir);

/// "1h02m", "3m05s", "42s".
std::string FormatDuration(double seconds);

/// One line: steps, steps/s, last return, eval success, λ, ETA.
std::string ProgressLine(const RunSnapshot& snapshot);

using cher::WriteFileAtomically;

/// Records the live processes: host, coordinator pid, port, wall seconds so far, children.
/// Once the run has ended, `stop_reason` says why (the learner's error, "interrupted", ...).
void WritePidsJson(const std::string& run_dir, int port, double wall_s,
                   const std::vector<ChildStatus>& children, const std::string& stop_reason = "");

/// Wall seconds recorded by earlier coordinator sessions of this run (0 when none).
double PreviousWallSeconds(const std::string& run_dir);

/// Writes summary.json from the run's CSV files and the children's final states.
/// `stop_reason` says why the run ended ("steps reached", "eval success 0.85 >= 0.8").
void WriteSummaryJson(const std::string& run_dir, const config::RunConfig& config, double wall_s,
                      const std::vector<ChildStatus>& children, const std::string& stop_reason);

}  // namespace cher::coordinator
