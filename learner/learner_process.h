#pragma once
/// @file
/// cher-learner: ingests chunks, runs the learning core at the configured update-to-data ratio,
/// broadcasts weights, publishes flow control and metrics, and writes the run directory.

#include <atomic>
#include <chrono>
#include <deque>
#include <map>
#include <memory>
#include <string>

#include "common/config/run_config.h"
#include "common/rl/learner_core.h"
#include "common/transport/channels.h"
#include "common/transport/lcm_transport.h"
#include "learner/actor_table.h"
#include "learner/inbox.h"
#include "learner/run_files.h"

namespace cher::learner {

/// One run's learner.
class LearnerProcess {
 public:
  /// Opens LCM and the run files in `run_dir`; with `resume`, restores checkpoints/latest.ckpt
  /// (or, when it fails its checksums, previous.ckpt) and moves the rows written after it to
  /// the *.superseded.csv files.
  /// @throws cher::Error when LCM cannot start, the run directory is unusable, or no checkpoint
  /// is good.
  LearnerProcess(const config::RunConfig& config, const std::string& run_dir, bool resume);
  ~LearnerProcess();

  /// Trains until run.steps (or eval.stop_success) is reached or a stop is requested, then
  /// checkpoints, tells the actors to stop and flushes every file. Returns the exit code.
  int Run();

  /// Asks Run to finish (from a signal handler: only sets a flag).
  static void RequestStop() { stop_requested_ = true; }

 private:
  using Clock = std::chrono::steady_clock;

  void HandleChunk(ReceivedChunk& received);
  void HandleEpisode(const EpisodeSummary& episode);
  void HandleHeartbeat(const Heartbeat& heartbeat);
  void TrackEpisodes(const TransitionChunk& chunk);
  void JournalStartRecord();
  /// An ingest record of this incarnation, numbered next, with the core's counters now.
  IngestRecord NextIngestRecord();
  void Periodic(bool force);
  void PublishWeights();
  void PublishControl(ControlCommand command, const std::string& reason);
  void PublishHeartbeat(const char* state);
  void PublishConfig();
  void WriteProgress();
  void WriteTransport();
  void Checkpoint();
  void Restore();
  void RestoreProcessPart(std::istream& in);
  void SupersedeRowsAfterCheckpoint();
  void FinishRun(const std::string& why);
  void Log(const std::string& line) const;
  template <typename Plain>
  void Publish(transport::Stream stream, const Plain& message);

  config::RunConfig config_;
  std::string run_dir_;
  int64_t config_hash_;
  int64_t incarnation_;
  std::unique_ptr<transport::LcmTransport> transport_;
  std::unique_ptr<Inbox> inbox_;
  rl::LearnerCore core_;
  ActorTable actors_;
  CsvAppender progress_, episodes_, eval_;
  Journal journal_;

  int64_t version_ = 0;  // newest published weights version (this incarnation)
  int64_t updates_at_last_weights_ = 0;
  int64_t ingest_record_index_ = 0;
  int64_t next_checkpoint_at_ = 0;
  int64_t episodes_count_ = 0;
  bool config_journaled_ = false;
  bool done_ = false;
  std::deque<double> recent_returns_;  // last 100 training episode returns
  double last_eval_success_ = 0.0;
  double last_eval_return_ = 0.0;
  int64_t last_eval_version_ = 0;
  bool finishing_ = false;
  bool chunks_since_control_ = false;  // ingested chunks whose credit no CONTROL has returned yet
  static constexpr double kControlPeriodS = 0.1;         // CONTROL cadence when no chunks arrive
  static constexpr double kControlAfterChunksS = 0.005;  // and soonest after chunks arrive
  struct EpisodeSum {
    double ret = 0.0;
    int32_t length = 0;
  };
  std::map<ActorKey, EpisodeSum> open_episodes_;
  struct EvalSum {
    int64_t learner_steps = 0;
    int episodes = 0;
    double success = 0.0, ret = 0.0;
    std::vector<double> target_success;
    std::vector<int> target_episodes;
    std::vector<double> extras;  // sums of the task's eval_extras, in its order
  };
  std::map<int64_t, EvalSum> evals_;  // by weights version
  Clock::time_point start_, last_control_, last_heartbeat_, last_config_, last_log_,
      last_weights_send_;
  int64_t steps_at_last_log_ = 0, updates_at_last_log_ = 0;
  Clock::time_point time_at_last_log_;
  std::vector<WeightsFragment> last_fragments_;
  static std::atomic<bool> stop_requested_;
};

}  // namespace cher::learner
