#pragma once
/// @file
/// Training runs of real processes for the multi-process suites (transport, e2e): started with
/// `cher-coordinator train` (cher-bench's sibling binary) and read back from their run
/// directories (DESIGN.md §5).

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace cher::bench {

/// A scratch folder for runs, removed with everything in it when destroyed.
class ScratchDir {
 public:
  /// Creates a fresh folder under the system's temporary directory.
  ScratchDir();
  ~ScratchDir();
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  /// The folder.
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

/// Trains `algo` on `env` with `actors` training actors (plus the eval actor when the config
/// enables it) for `steps` steps into `parent`, with progress rows every 0.25 s and `sets`
/// ("section.key=value") over the shipped config; returns the run directory.
/// @throws cher::Error when the run fails (naming its log).
std::filesystem::path Train(const std::filesystem::path& parent, const std::string& env, int actors,
                            int64_t steps, const std::vector<std::string>& sets);

/// Rates read from a run's progress.csv.
struct RunRates {
  double steps_per_s = 0.0;    ///< environment steps the learner ingested per second
  double updates_per_s = 0.0;  ///< worker updates per second
};

/// The whole run's rates: from the learner's start to the last row below the step budget. Not to
/// the first row at it: that row comes a log interval after the budget, or, when the final
/// evaluation is quicker, only after the final checkpoint (0.4 s on point-maze, where the run
/// trains for 6 s), and neither is training. @throws cher::Error on too few rows.
RunRates WholeRunRates(const std::filesystem::path& run_dir, int64_t budget);

/// Rates over the rows from the first at `from_fraction` × budget to the last below the budget.
/// @throws cher::Error on too few rows, or when the run never reaches its budget.
RunRates WindowRates(const std::filesystem::path& run_dir, int64_t budget, double from_fraction);

/// What a step cost the run's training actors while they acted (policy, simulator, chunk; not
/// their waits for credit), in microseconds, averaged over the actors: the figure each logs at
/// its exit (logs/actor-N.log). @throws cher::Error when no actor log has it.
double ActingUsPerStep(const std::filesystem::path& run_dir);

/// Chunks a run's learner received (transport.csv, every actor).
struct ChunkCounts {
  int64_t received = 0;  ///< passed every check
  int64_t lost = 0;      ///< missing from the sequence (whether UDP or the inbox dropped them)
};

/// The chunk counts of transport.csv. @throws cher::Error when it counts no chunks.
ChunkCounts ChunkCountsOf(const std::filesystem::path& run_dir);

}  // namespace cher::bench
