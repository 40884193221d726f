#pragma once
/// @file
/// The files of a run directory (DESIGN.md §5) as the coordinator reads and writes them:
/// progress and evaluation tails, pids.json (which processes run where), summary.json (final
/// figures; its presence marks a finished run).

#include <sys/types.h>

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/config/run_config.h"
#include "common/util/atomic_file.h"
#include "common/util/csv.h"
#include "common/util/supervisor.h"

namespace cher::coordinator {

/// One process recorded in pids.json.
struct ProcessEntry {
  std::string name;
  pid_t pid = 0;
  bool alive = false;  ///< checked when read: same host and the pid exists
};

/// A run's final_eval.csv (`cher-coordinator evaluate`): its kept policy on the common episodes.
struct FinalEvalSummary {
  std::string episode_set;  ///< "common-v1"
  int episodes_per_target = 0;
  bool has_targets = false;  ///< false on a task without targets: its target column is −1
  int64_t policy_steps = 0;
  std::optional<double> success;  ///< mean over every episode; none on a task without success
  double ret = 0.0;               ///< mean return
  /// The task's eval_extras' means, in its order (NaN where the file lacks one).
  std::vector<std::pair<std::string, double>> extras;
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
  std::string precision = "fp32";  ///< how its learner's networks multiplied (nn.precision)
  /// learner.threads from its config.toml (0: "auto", which a run resolves before writing it).
  int learner_threads = 0;
  bool finished = false;  ///< summary.json exists
  std::optional<double> steps;
  std::optional<double> steps_per_s;
  std::optional<double> return_mean100;
  std::optional<double> lambda;
  std::optional<double> eval_success;  ///< newest eval.csv row
  std::optional<double> eval_return;
  std::optional<double> wall_s;  ///< from summary.json, else pids.json
  /// progress.csv's last learner_cpu_s: the learner's CPU seconds (none before the column).
  std::optional<double> learner_cpu_s;
  /// Seconds since the learner last wrote progress.csv (none before its first row).
  std::optional<double> progress_age_s;
  /// After how long without a progress row the learner counts as silent: three of its log
  /// intervals (a row comes every one).
  double silent_after_s = 0.0;
  std::string host;  ///< where the coordinator runs (pids.json)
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
  /// Whether eval.csv holds the final evaluation: a row at the final step (or, for a run that
  /// stopped early on its success, its last row). A finished run without one reports none.
  bool has_final_eval = false;
  /// Why the run counts as diverged (a non-finite loss or value in progress.csv, a worker
  /// value above its bound, or a finished run without an evaluation though evaluation was on);
  /// empty when it did not.
  std::string diverged;
  /// The first progress.csv step at which it had (none for a run without evaluations).
  std::optional<double> diverged_at_step;
  /// final_eval.csv, when the run has been evaluated on the common episodes.
  std::optional<FinalEvalSummary> final_eval;

  /// Seconds left at the current rate, when known.
  std::optional<double> eta_s() const;
};

/// Whether `dir` holds a run (a config.toml).
bool IsRunDir(const std::string& dir);

/// `dir` itself when it is a run directory, else its immediate subdirectories that are, sorted.
std::vector<std::string> FindRunDirs(const std::string& dir);

/// Reads what `dir` holds. A finished run's files (summary.json present) are complete, so they
/// are read strictly (ReadCompleteCsv) and must still agree with what summary.json recorded at
/// the finish; an unfinished run's last CSV line without its newline is the row being written,
/// and left out. @throws cher::Error naming the file when its config.toml is unreadable, its
/// summary.json is not JSON, or a finished run's progress.csv or eval.csv is torn, holds a field
/// that is no number, or disagrees with summary.json (its steps, its final evaluation).
RunSnapshot ReadRunSnapshot(const std::string& dir);

/// A CSV file no writer appends to any more (a finished run's): every line ends in a newline
/// (cher's writers end every row with one), every row has the header's field count, and every
/// field is a number or empty. An absent or empty file is an empty table. @throws cher::Error
/// naming the file, the byte offset and the line of the first damage.
CsvTable ReadCompleteCsv(const std::string& path);

/// final_eval.csv of `dir`, if any. @throws cher::Error for a malformed one (no rows, a row
/// whose episode set or policy steps differ from the first's).
std::optional<FinalEvalSummary> ReadFinalEval(const std::string& dir,
                                              const std::vector<std::string>& extras);

/// "1h02m", "3m05s", "42s".
std::string FormatDuration(double seconds);

/// One line: steps, steps/s, last return, eval success, λ, ETA.
std::string ProgressLine(const RunSnapshot& snapshot);

using cher::WriteFileAtomically;

/// What the run's earlier coordinator sessions (its segments) left in pids.json: their wall
/// seconds, their restarts by process name and how many there were. Zero for a new run.
struct EarlierSegments {
  double wall_s = 0.0;
  std::map<std::string, int> restarts;
  int count = 0;
};

/// Reads them from `run_dir`'s pids.json before this session overwrites it.
EarlierSegments ReadEarlierSegments(const std::string& run_dir);

/// Records the live processes: host, coordinator pid, port, wall seconds so far (the earlier
/// segments' included), children with their restarts summed over every segment, and the
/// segments so far. Once the run has ended, `stop_reason` says why (the learner's error,
/// "interrupted", ...).
void WritePidsJson(const std::string& run_dir, int port, double wall_s,
                   const std::vector<ChildStatus>& children, const std::string& stop_reason = "",
                   const EarlierSegments& earlier = {});

/// The row of `eval` (eval.csv) that is the run's final evaluation: the last at or past
/// `target_steps`, or, when `progress` (progress.csv) ends before the budget (a run stopped on
/// its success), the last row. nullopt when there is none.
std::optional<size_t> FinalEvalRow(const CsvTable& eval, const CsvTable& progress,
                                   int64_t target_steps);

/// Writes summary.json from the run's CSV files and the children's final states.
/// `stop_reason` says why the run ended ("steps reached", "eval success 0.85 >= 0.8").
void WriteSummaryJson(const std::string& run_dir, const config::RunConfig& config, double wall_s,
                      const std::vector<ChildStatus>& children, const std::string& stop_reason,
                      const EarlierSegments& earlier = {});

}  // namespace cher::coordinator
