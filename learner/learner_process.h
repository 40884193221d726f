#pragma once
/// @file
/// cher-learner: ingests chunks, runs the learning core at the configured update-to-data ratio,
/// broadcasts weights, publishes flow control and metrics, and writes the run directory.

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include "common/config/run_config.h"
#include "common/rl/learner_core.h"
#include "common/transport/channels.h"
#include "common/transport/refusal_report.h"
#include "common/transport/transport.h"
#include "learner/actor_table.h"
#include "learner/broadcaster.h"
#include "learner/checkpointing.h"
#include "learner/eval_schedule.h"
#include "learner/inbox.h"
#include "learner/recorder.h"
#include "learner/run_files.h"

namespace cher::learner {

/// One run's learner.
class LearnerProcess {
 public:
  /// Opens the run files in `run_dir` and talks on `transport` (its receiving side handled by
  /// the inbox's thread from Run on); with `resume`, restores the newest good checkpoint
  /// (Checkpointing::Restore) and moves the rows written after it to the *.superseded.csv files.
  /// @pre `transport` outlives the learner.
  /// @throws cher::Error when the run directory is unusable or no checkpoint is good.
  LearnerProcess(const config::RunConfig& config, const std::string& run_dir, bool resume,
                 transport::Transport* transport);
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
  void JournalStartRecord();
  /// An ingest record of this incarnation, numbered next, with the core's counters now.
  IngestRecord NextIngestRecord();
  void Periodic(bool force);
  void PublishWeights();
  // the policy of every grid step the run has just reached, kept for its evaluation
  void TakeDueEvaluations();
  // hands the oldest owed evaluation to the eval actor: at once when it is new, again after a
  // silence (an eval actor restarted or episodes lost)
  void SendOwedEvaluation(bool force);
  void PublishControl(ControlCommand command, const std::string& reason);
  void PublishHeartbeat(const char* state);
  void PublishConfig();
  void WriteProgress();
  void WriteCheckpoint();
  void WriteTransport();
  void SupersedeRowsAfterCheckpoint();
  // checkpoints, flushes and stops the actors; when the run has ended (not merely been stopped),
  // keeps its policy as policy.ckpt
  void FinishRun(const std::string& why, bool run_ended = true);
  void WritePolicy();
  void LogScheduleChanges();
  // Whether learner.silent_actors_stop_s has passed with no training actor heard (since the
  // later of `started_utime` and the last one heard); if so, finishes (a checkpoint) and says why.
  bool ActorsSilentTooLong(int64_t started_utime);
  void Log(const std::string& line) const;

  config::RunConfig config_;
  std::string run_dir_;
  int64_t config_hash_;
  int64_t incarnation_;
  transport::Transport* transport_;
  std::unique_ptr<Inbox> inbox_;
  rl::LearnerCore core_;
  ActorTable actors_;
  Broadcaster broadcaster_;
  Recorder recorder_;
  Checkpointing checkpointing_;
  Journal journal_;
  EvalSchedule eval_schedule_;
  transport::RefusalReport refusal_report_;  // refused sends, logged at a bounded rate

  int64_t updates_at_last_weights_ = 0;
  int64_t ingest_record_index_ = 0;
  bool config_journaled_ = false;
  bool done_ = false;
  bool finishing_ = false;
  // the update schedules last logged, by level (worker, manager): the tuners' choices at 2+ threads
  std::optional<rl::UpdateSchedule> logged_schedule_[2];
  bool chunks_since_control_ = false;  // ingested chunks whose credit no CONTROL has returned yet
  static constexpr double kControlPeriodS = 0.1;         // CONTROL cadence when no chunks arrive
  static constexpr double kControlAfterChunksS = 0.005;  // and soonest after chunks arrive
  Clock::time_point last_control_, last_heartbeat_, last_config_, last_log_, last_weights_resend_;
  // the owed evaluation last sent, and when it was sent or one of its episodes last arrived
  int64_t eval_sent_step_ = -1;
  Clock::time_point eval_heard_at_;
  static constexpr double kEvalSilenceS = 10.0;
  static std::atomic<bool> stop_requested_;
};

}  // namespace cher::learner
