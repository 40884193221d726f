#pragma once
/// @file
/// The tables of a sweep's report: each configuration's final figures over its seeds (every
/// seed's value, the mean, the IQM and an interval named by its method, honest for its n:
/// statistics.h), and every pair of configurations of one task compared on each measure
/// (difference, Welch's p, the permutation p, P(X > Y)). Runs that diverged are listed and left
/// out, counted in the table. The same figures go to report/final.csv and
/// report/comparisons.csv, which docs/RESULTS.md's ledger is checked against.

#include <filesystem>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "coordinator/run_files.h"

namespace cher::coordinator {

/// The runs of one configuration of one task.
struct ConfigurationRuns {
  std::string label;
  std::vector<const RunSnapshot*> runs;
};

/// One measure of one configuration over its seeds.
struct MeasureOverSeeds {
  std::string measure;   ///< "final success", "return_mean100", ...
  std::string episodes;  ///< which episodes give it, e.g. "common-v1, 100 per target"
  std::vector<uint64_t> seeds;
  std::vector<double> values;  ///< one per seed, in seed order
  int diverged = 0;            ///< runs left out for having diverged
};

/// Each measure of `config` over its runs that did not diverge: return_mean100, then the final
/// evaluation — from final_eval.csv (the common episodes) when every run has one of the same
/// set, else from eval.csv's final row (each run's own episodes), said in `episodes`. With
/// `with_own`, eval.csv's final row follows the common episodes' measures too: what a
/// configuration evaluated both ways has in common with one evaluated only on its own.
std::vector<MeasureOverSeeds> MeasuresOf(const ConfigurationRuns& config, bool with_own = false);

/// Writes the "Final performance over seeds" and "Comparisons" sections into `md`, and
/// final.csv and comparisons.csv into `report_dir`, for the configurations of each task. Where
/// only some configurations of a task have the common final evaluation, every one of that task
/// also shows its own (MeasuresOf's `with_own`), and the pairs are compared on those.
void WriteFinalTables(const std::map<std::string, std::vector<ConfigurationRuns>>& by_env,
                      const std::filesystem::path& report_dir, std::ostream& md);

/// For each task with evaluation targets, the best success each kept run's evaluations reached
/// at each target over training and the first step they did (HIRO's protocol: the best policy;
/// optimistic, the best of many evaluations of a few episodes each), into `md`.
void WriteBestPerTarget(const std::map<std::string, std::vector<ConfigurationRuns>>& by_env,
                        std::ostream& md);

/// Each configuration's learner CPU seconds and wall seconds per 1 000 environment steps over
/// its finished runs whose progress.csv has learner_cpu_s, per seed and as a mean, into `md`.
void WriteLearnerCost(const std::map<std::string, std::vector<ConfigurationRuns>>& by_env,
                      std::ostream& md);

/// The all-human reference of each task whose runs have a common final evaluation, where one of
/// `dirs` holds it: `all-human-<env>-<episode set>.csv` (`cher-actor --final-eval RUN --as-human
/// --final-out FILE`: the same episodes, every vehicle driven by the simulator's own model). Writes
/// the mean over its episodes of the return and of each of the runs' final measures into `md`.
/// @throws cher::Error naming the file when it holds other episodes than the runs' final
/// evaluation (another set, or another count per target) or lacks one of those measures.
void WriteAllHumanTables(const std::map<std::string, std::vector<ConfigurationRuns>>& by_env,
                         const std::vector<std::string>& dirs, std::ostream& md);

}  // namespace cher::coordinator
