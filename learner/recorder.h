#pragma once
/// @file
/// The learner's record of a run (DESIGN.md §5): episodes.csv from the episode ends in the chunks
/// it ingests, eval.csv from the evaluation actor's episode summaries, progress.csv from the
/// learning core's counters, and transport.csv from the actor table. Knows nothing of LCM: the
/// learner process hands it what arrived and publishes what it returns.

#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/envs/env.h"
#include "common/messages/messages.h"
#include "common/rl/learner_core.h"
#include "common/util/binary_io.h"
#include "learner/inbox.h"
#include "learner/run_files.h"

namespace cher::learner {

/// progress.csv's columns, in order.
const std::vector<std::string>& ProgressColumns();

/// One whole evaluation: every target's episodes of one weights version.
struct Evaluation {
  int64_t weights_version = 0;
  int64_t learner_steps = 0;
  int episodes = 0;
  double success = 0.0;  ///< NaN for a task without success
  double ret = 0.0;
  std::vector<double> extras;  ///< the task's eval_extras' means, in its order
};

/// What a progress row measured, for the METRICS message.
struct ProgressFigures {
  double steps_per_s = 0.0;  ///< since the previous row
  double updates_per_s = 0.0;
  double return_mean100 = 0.0;  ///< mean return of the last 100 training episodes
  double rss_mb = 0.0;
};

/// The run files a learner writes while it trains.
class Recorder {
 public:
  /// Opens (or creates) the tables in `run_dir` for `task`, whose evaluations have
  /// `eval_episodes` episodes per target. @throws cher::Error when a file cannot be opened.
  Recorder(const std::string& run_dir, const envs::EnvSpec& task, int eval_episodes);

  /// Moves the rows a killed incarnation wrote after `steps` to the *.superseded.csv files.
  /// @returns the rows moved.
  int64_t SupersedeAfter(int64_t steps);

  /// Adds an ingested chunk's steps to its actor's open episode; every episode it ends is one
  /// row of episodes.csv at `learner_steps`.
  void TrackEpisodes(const TransitionChunk& chunk, int64_t learner_steps);

  /// Adds one evaluation episode of the evaluation at grid step episode.learner_steps, whose
  /// block of episodes it holds at episode.episode_index; when it completes that evaluation,
  /// writes the eval.csv row and returns it. An episode already held (a restarted eval actor
  /// plays the block again), one of a recorded step or one outside the block is not counted.
  std::optional<Evaluation> AddEvalEpisode(const EpisodeSummary& episode);

  /// The grid steps eval.csv has a row for (rows superseded by a resume excluded).
  const std::set<int64_t>& recorded_eval_steps() const { return recorded_eval_steps_; }

  /// Starts the clocks of progress.csv (its wall_s, learner_cpu_s and rates) at the core's
  /// counters now.
  void StartClock(int64_t steps, int64_t updates_worker);

  /// Writes one progress.csv row and flushes the tables; the rates are since the row before
  /// (or the clock's start). `q_manager` is LearnerCore::q_manager; `publish_refused` the sends
  /// this learner incarnation's transport was refused (the column adds the earlier segments').
  ProgressFigures WriteProgress(const rl::LearnerMetrics& metrics, int64_t weights_version,
                                int64_t replay_size, double q_manager = 0.0,
                                int64_t publish_refused = 0);

  /// Rewrites transport.csv (atomically): the rows earlier learner incarnations of the run wrote
  /// (read when the recorder was made), then the actor table's `rows` of this one, each ending
  /// in its learner incarnation, so the file's sums are the run's over every segment. The
  /// earlier rows are matched to `columns` by name: a column a segment did not write (one added
  /// since, such as host and last_heard_s) is empty in its rows.
  void WriteTransport(int64_t learner_incarnation, const std::vector<std::string>& columns,
                      const std::vector<std::vector<std::string>>& rows) const;

  /// Flushes every table.
  void Flush();

  int64_t episodes() const { return episodes_count_; }
  /// The last evaluation's success (0 before one, NaN for a task without success) and return.
  double last_eval_success() const { return last_eval_success_; }
  double last_eval_return() const { return last_eval_return_; }

  /// The checkpoint's process part holds the totals, then a field of the learner's own, then
  /// the open episodes: the layout of checkpoints written before the recorder was a part.
  void SaveTotals(BinaryWriter& out) const;
  void SaveOpenEpisodes(BinaryWriter& out) const;
  void LoadTotals(BinaryReader& in);
  /// @throws cher::Error for an implausible count.
  void LoadOpenEpisodes(BinaryReader& in);

 private:
  using Clock = std::chrono::steady_clock;
  struct EpisodeSum {
    double ret = 0.0;
    int32_t length = 0;
  };
  struct EvalSum {
    int64_t learner_steps = 0;
    int64_t weights_version = 0;
    std::vector<bool> held;  // by index in the evaluation's block of episodes
    int episodes = 0;
    double success = 0.0, ret = 0.0;
    std::vector<double> target_success;
    std::vector<int> target_episodes;
    std::vector<double> extras;  // sums of the task's eval_extras, in its order
  };
  void WriteEvalRow(const Evaluation& evaluation, const EvalSum& sum);

  std::string run_dir_;
  envs::EnvSpec task_;
  int eval_episodes_;
  CsvAppender progress_, episodes_, eval_;
  int64_t episodes_count_ = 0;
  std::deque<double> recent_returns_;  // last 100 training episode returns
  double last_eval_success_ = 0.0;
  double last_eval_return_ = 0.0;
  std::map<ActorKey, EpisodeSum> open_episodes_;
  std::map<int64_t, EvalSum> evals_;  // by grid step
  std::set<int64_t> recorded_eval_steps_;
  CsvTable earlier_transport_;  // transport.csv as the run's earlier segments left it
  double wall_before_ = 0.0;    // the learner wall time of the segments this one continues
  int64_t refused_before_ = 0;  // and their refused sends
  double cpu_before_ = 0.0;     // and the learner CPU time they used
  Clock::time_point start_, time_at_last_row_;
  double cpu_start_ = 0.0;  // this process's CPU time when the clocks started
  int64_t steps_at_last_row_ = 0, updates_at_last_row_ = 0;
};

}  // namespace cher::learner
