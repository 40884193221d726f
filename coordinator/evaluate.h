#pragma once
/// @file
/// `cher-coordinator evaluate RUN|SWEEP [--episodes N]`: each finished run's kept policy
/// (policy.ckpt) played on its task's common episode set (actor/final_eval.h: the same episodes
/// for every run and algorithm of a task, whatever their seeds or resumes), deterministically,
/// several runs at once up to the cores, into RUN/final_eval.csv. `report` takes it as the final
/// measure where it is present.

#include <iosfwd>
#include <string>
#include <vector>

namespace cher::coordinator {

/// Episodes per target when none is asked: 100, and 20 on the traffic tasks (no success
/// measure; an episode there is 1 500 steps after 1 500 of warm-up).
inline constexpr int kFinalEvalEpisodes = 100;
inline constexpr int kFinalEvalEpisodesTraffic = 20;

struct EvaluateOptions {
  std::string dir;      ///< a run directory, or a directory of runs (a sweep's)
  int episodes = 0;     ///< per target; 0: kFinalEvalEpisodes / kFinalEvalEpisodesTraffic
  int jobs = 0;         ///< runs evaluated at once; 0: the CPUs this process may use
  std::string bin_dir;  ///< where cher-actor is; "": beside this executable
};

/// What would be evaluated, checked before anything runs: each run of `dir` finished, keeping a
/// policy of its own, and (in a sweep directory) one of the sweep's runs. @returns the run
/// directories. @throws cher::Error listing every run refused and why.
std::vector<std::string> RunsToEvaluate(const std::string& dir);

/// Evaluates them. Returns the exit code: 0 when every run's final_eval.csv was written, 2 when
/// the input was refused (nothing is touched), 1 when an evaluation failed (its log named).
int EvaluateRuns(const EvaluateOptions& options, std::ostream& out, std::ostream& err);

}  // namespace cher::coordinator
