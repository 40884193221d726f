#include "learner/learner_process.h"

#include <algorithm>
#include <cstdio>
#include <optional>
#include <thread>

#include "common/config/run_identity.h"
#include "common/nn/precision.h"
#include "common/rl/policy_file.h"
#include "common/transport/channels.h"
#include "common/util/check.h"
#include "common/util/process.h"

namespace cher::learner {

namespace t = cher::transport;

std::atomic<bool> LearnerProcess::stop_requested_{false};

namespace {

t::ExpectedDims DimsOf(const rl::TaskSpec& task) {
  const rl::TaskShape& s = task.shape;
  return {s.obs_dim, s.context_dim, s.goal_dim, s.action_dim,
          static_cast<int32_t>(task.image.size())};
}

}  // namespace

LearnerProcess::LearnerProcess(const config::RunConfig& config, const std::string& run_dir,
                               bool resume, t::Transport* transport)
    : config_(config),
      run_dir_(run_dir),
      config_hash_(config::ConfigHash(config)),
      incarnation_(NewIncarnation()),
      transport_(transport),
      inbox_(std::make_unique<Inbox>(transport_, config.run.run_id, DimsOf(config::TaskOf(config)),
                                     config.learner.ingest_queue)),
      core_(config.algo, config::TaskOf(config)),
      actors_(config_, config_hash_),
      broadcaster_(config_, incarnation_, config_hash_, transport_, core_.PolicyWeights()),
      recorder_(run_dir, config.task, config.eval.episodes),
      checkpointing_(run_dir, config.learner.checkpoint_every_steps,
                     config.learner.checkpoint_replay,
                     {config.run.run_id, config::IdentityHash(config), 0},
                     [this](const std::string& line) { Log(line); }),
      journal_(run_dir + "/journal.lcm"),
      eval_schedule_(rl::EvalGrid{config.eval.every_steps, config.run.steps}) {
  if (journal_.cut_bytes() > 0) {
    Log("journal: cut a torn tail of " + std::to_string(journal_.cut_bytes()) + " bytes after " +
        std::to_string(journal_.events_found()) + " complete events");
  }
  if (resume) checkpointing_.Restore(&core_, &recorder_, &eval_schedule_);
  if (resume || journal_.events_found() > 0) {
    // a run this learner continues, from a checkpoint or (killed before its first) afresh
    SupersedeRowsAfterCheckpoint();
    actors_.JoinStreamsMidway();
  }
  // evaluations a killed incarnation recorded after its checkpoint are not owed again
  eval_schedule_.DropRecorded(recorder_.recorded_eval_steps());
  if (eval_schedule_.pending() > 0) {
    Log(std::to_string(eval_schedule_.pending()) + " evaluation" +
        (eval_schedule_.pending() == 1 ? "" : "s") +
        " owed from before the resume, the first at step " +
        std::to_string(eval_schedule_.Oldest()->learner_steps));
  }
  last_control_ = last_heartbeat_ = last_config_ = last_log_ = last_weights_resend_ = Clock::now();
  recorder_.StartClock(core_.metrics().steps, core_.metrics().updates_worker);
  for (const std::string& note : config::PaperRangeNotes(config_)) Log("note: " + note);
  Log("incarnation " + std::to_string(incarnation_) + " on " + transport_->url() + ", run " +
      config.run.run_id + ", " + nn::PrecisionName(core_.worker().critic1().precision()) +
      " products" +
      (resume ? " (resumed at step " + std::to_string(core_.metrics().steps) + ")" : ""));
  Log("weights: " + std::to_string(broadcaster_.fragments_per_version()) + " fragment" +
      (broadcaster_.fragments_per_version() == 1 ? "" : "s") + " of " +
      std::to_string(broadcaster_.fragment_payload()) + " B a version, " +
      std::to_string(broadcaster_.resend_copies()) +
      (broadcaster_.resend_copies() == 1 ? " copy" : " copies") +
      " every resend (learner.weights_fragment_bytes, weights_resend_copies)");
}

LearnerProcess::~LearnerProcess() {
  if (inbox_) inbox_->Stop();
}

void LearnerProcess::Log(const std::string& line) const {
  std::fprintf(stderr, "[learner] %s\n", line.c_str());
}

int LearnerProcess::Run() {
  inbox_->Start();
  PublishConfig();
  JournalStartRecord();
  PublishWeights();
  PublishControl(ControlCommand::kRun, "");
  PublishHeartbeat("running");
  Clock::time_point final_started;
  const int64_t started_utime = NowUtime();
  for (;;) {
    if (stop_requested_) {
      FinishRun("stop requested by signal", /*run_ended=*/false);
      return 0;
    }
    if (auto item = inbox_->Pop(5)) {
      if (auto* chunk = std::get_if<ReceivedChunk>(&*item)) {
        HandleChunk(*chunk);
      } else if (auto* episode = std::get_if<EpisodeSummary>(&*item)) {
        HandleEpisode(*episode);
      } else {
        HandleHeartbeat(std::get<Heartbeat>(*item));
      }
    }
    const std::string thread_error = inbox_->thread_error();
    CHER_THROW_UNLESS(thread_error.empty(), "LCM receive thread failed: ", thread_error);
    if (done_) return 0;
    Periodic(false);
    if (!finishing_ && ActorsSilentTooLong(started_utime)) return kExitWillRecur;
    if (!finishing_ && core_.metrics().steps >= config_.run.steps) {
      if (!config_.eval.enabled) {
        FinishRun("step budget reached");
        return 0;
      }
      // the final step's policy is owed its evaluation (TakeDueEvaluations took it); acting
      // pauses while the eval actor catches up with every evaluation owed
      finishing_ = true;
      final_started = Clock::now();
      PublishControl(ControlCommand::kPause, "final evaluation");
      Log("step budget reached at " + std::to_string(core_.metrics().steps) + "; waiting for " +
          std::to_string(eval_schedule_.pending()) + " evaluation" +
          (eval_schedule_.pending() == 1 ? "" : "s") + ", the last the final one at step " +
          std::to_string(config_.run.steps));
      if (eval_schedule_.Complete()) {  // a resumed run whose evaluations were all recorded
        FinishRun("step budget reached and evaluated");
        return 0;
      }
    }
    if (finishing_ && Clock::now() - final_started >
                          std::chrono::duration<double>(config_.eval.final_timeout_s)) {
      FinishRun("step budget reached without the final evaluation: " +
                std::to_string(eval_schedule_.pending()) + " evaluation" +
                (eval_schedule_.pending() == 1 ? "" : "s") + " still owed after " +
                std::to_string(config_.eval.final_timeout_s) + " s");
      return 0;
    }
  }
}

bool LearnerProcess::ActorsSilentTooLong(int64_t started_utime) {
  const double limit_s = config_.learner.silent_actors_stop_s;
  if (limit_s <= 0) return false;
  const double silent_s =
      1e-6 * static_cast<double>(NowUtime() - std::max(actors_.last_heard_utime(), started_utime));
  if (silent_s <= limit_s) return false;
  const std::string why = "no training actor heard for " + Cell(silent_s) +
                          " s (learner.silent_actors_stop_s = " + Cell(limit_s) + ")";
  FinishRun(why, /*run_ended=*/false);
  // an error line, which the coordinator keeps as the run's stop reason
  std::fprintf(stderr, "cher-learner: %s; checkpointed: resume once actors can reach it\n",
               why.c_str());
  return true;
}

void LearnerProcess::HandleChunk(ReceivedChunk& received) {
  if (finishing_) return;  // the budget is spent: later steps are not trained on
  const TransitionChunk& chunk = received.chunk;
  std::string line;
  const ChunkVerdict verdict = actors_.OnChunk(chunk, broadcaster_.version(), &line);
  if (!line.empty()) Log(line);
  if (verdict != ChunkVerdict::kIngest) return;

  const int64_t updates_before = core_.metrics().updates_worker;
  journal_.Write(t::ChannelName(config_.run.run_id, t::Stream::kTransitions),
                 received.received_utime, received.bytes);
  if (core_.Ingest(chunk) == rl::IngestStatus::kAccepted) {
    recorder_.TrackEpisodes(chunk, core_.metrics().steps);
  }
  chunks_since_control_ = true;
  core_.RunDueUpdates();
  LogScheduleChanges();
  TakeDueEvaluations();

  IngestRecord record = NextIngestRecord();
  record.updates_before = updates_before;
  record.actor_ids = {chunk.actor_id};
  record.actor_incarnations = {chunk.actor_incarnation};
  record.seqs = {chunk.seq};
  const std::vector<uint8_t> bytes = broadcaster_.Publish(t::Stream::kIngest, record);
  journal_.Write(t::ChannelName(config_.run.run_id, t::Stream::kIngest), record.utime, bytes);

  if (core_.metrics().updates_worker - updates_at_last_weights_ >=
      config_.learner.weights_every_updates) {
    PublishWeights();
  }
  if (checkpointing_.DueAt(core_.metrics().steps)) WriteCheckpoint();
}

void LearnerProcess::LogScheduleChanges() {
  // which schedule each level's tuner keeps, at its first probe and whenever it changes: it moves
  // only the wall time (the bits are the same), but a user comparing runs' speeds wants to know
  const rl::Td3* levels[2] = {&core_.worker(), core_.manager()};
  for (int level = 0; level < 2; ++level) {
    if (levels[level] == nullptr) continue;
    const rl::ScheduleTuner& tuner = levels[level]->tuner();
    std::optional<rl::UpdateSchedule>& logged = logged_schedule_[level];
    if (tuner.probes() == 0 || logged == tuner.chosen()) continue;
    logged = tuner.chosen();
    constexpr double kMsPerUpdate = 1e3 / rl::ScheduleTuner::kBlockUpdates;
    char line[200];
    std::snprintf(line, sizeof line,
                  "%s updates: the %s schedule (ms an update in the best block: split %.3f, "
                  "owned %.3f, one thread %.3f)",
                  level == 0 ? "worker" : "manager", rl::UpdateScheduleName(tuner.chosen()),
                  kMsPerUpdate * tuner.best_block_seconds(rl::UpdateSchedule::kSplit),
                  kMsPerUpdate * tuner.best_block_seconds(rl::UpdateSchedule::kOwned),
                  kMsPerUpdate * tuner.best_block_seconds(rl::UpdateSchedule::kOneThread));
    Log(line);
  }
}

void LearnerProcess::WriteCheckpoint() {
  // the journal first: a checkpoint ahead of it (its last ingest records still in a buffer when
  // a kill came) would be a state the replay of the journal never reaches
  journal_.Sync();
  checkpointing_.Write(core_, recorder_, eval_schedule_);
}

void LearnerProcess::WritePolicy() {
  // the run's kept policy: what outlives its checkpoints (evaluate, video, transfer)
  const std::string path = run_dir_ + "/" + rl::kPolicyFileName;
  const std::string bytes = rl::EncodePolicyFile(
      rl::MakePolicyFile(core_, config_.run.run_id, config_.run.env, config::IdentityHash(config_),
                         config::ToToml(config_)));
  WriteFileAtomically(path, bytes);
  Log("kept the policy at step " + std::to_string(core_.metrics().steps) + " in " + path + " (" +
      Cell(static_cast<double>(bytes.size()) / (1 << 20)) + " MiB)");
}

IngestRecord LearnerProcess::NextIngestRecord() {
  IngestRecord record;
  record.utime = NowUtime();
  record.run_id = config_.run.run_id;
  record.learner_incarnation = incarnation_;
  record.record_index = ingest_record_index_++;
  record.learner_steps = core_.metrics().steps;
  record.updates_before = record.updates_after = core_.metrics().updates_worker;
  return record;
}

void LearnerProcess::JournalStartRecord() {
  // a record of no chunks right after the CONFIG: the counters this incarnation starts from (0
  // for a fresh run, the checkpoint's for a resumed one), so a replay knows the state to go on
  // from even when the incarnation ingests nothing before it dies
  const IngestRecord record = NextIngestRecord();
  journal_.Write(t::ChannelName(config_.run.run_id, t::Stream::kIngest), record.utime,
                 t::Encode(record));
}

void LearnerProcess::TakeDueEvaluations() {
  if (!config_.eval.enabled) return;
  while (eval_schedule_.Due(core_.metrics().steps)) {
    // the policy the actors get now is the one evaluated: a version of its own
    WeightsVersion weights = core_.PolicyWeights();
    weights.version = broadcaster_.PublishWeights(weights, core_.metrics().steps);
    updates_at_last_weights_ = core_.metrics().updates_worker;
    weights.learner_incarnation = incarnation_;
    eval_schedule_.Take(std::move(weights));
    if (eval_schedule_.pending() == 1) SendOwedEvaluation(true);
  }
}

void LearnerProcess::SendOwedEvaluation(bool force) {
  const WeightsVersion* owed = eval_schedule_.Oldest();
  if (owed == nullptr) return;
  const auto now = Clock::now();
  const bool silent = now - eval_heard_at_ > std::chrono::duration<double>(kEvalSilenceS);
  if (!force && owed->learner_steps == eval_sent_step_ && !silent) return;
  broadcaster_.PublishEvalWeights(*owed);
  eval_sent_step_ = owed->learner_steps;
  eval_heard_at_ = now;
}

void LearnerProcess::HandleEpisode(const EpisodeSummary& episode) {
  if (!episode.is_eval || episode.learner_incarnation != incarnation_) return;
  if (episode.learner_steps == eval_sent_step_) eval_heard_at_ = Clock::now();
  const std::optional<Evaluation> evaluation = recorder_.AddEvalEpisode(episode);
  if (!evaluation) return;
  eval_schedule_.Recorded(evaluation->learner_steps);
  SendOwedEvaluation(true);
  std::string measures =
      config_.task.has_success ? "success " + Cell(evaluation->success) + ", " : "";
  measures += "return " + Cell(evaluation->ret);
  for (size_t k = 0; k < evaluation->extras.size(); ++k) {
    measures += ", " + config_.task.eval_extras[k] + " " + Cell(evaluation->extras[k]);
  }
  Log("evaluation of version " + std::to_string(evaluation->weights_version) + " at step " +
      std::to_string(evaluation->learner_steps) + ": " + measures);
  if (finishing_ && eval_schedule_.Complete()) {
    FinishRun("step budget reached and evaluated");
  } else if (config_.eval.stop_success > 0 && evaluation->success >= config_.eval.stop_success) {
    FinishRun("evaluation success " + Cell(evaluation->success) + " reached eval.stop_success");
  }
}

void LearnerProcess::HandleHeartbeat(const Heartbeat& heartbeat) {
  if (auto line = actors_.OnHeartbeat(heartbeat, NowUtime())) Log(*line);
}

void LearnerProcess::Periodic(bool force) {
  const auto now = Clock::now();
  auto due = [&](Clock::time_point& last, double period_s) {
    if (!force && now - last < std::chrono::duration<double>(period_s)) return false;
    last = now;
    return true;
  };
  // credit returns soon after chunks come in, so a fast actor never waits out a whole period
  if (due(last_control_, chunks_since_control_ ? kControlAfterChunksS : kControlPeriodS)) {
    PublishControl(finishing_ ? ControlCommand::kPause : ControlCommand::kRun,
                   finishing_ ? "final evaluation" : "");
  }
  if (due(last_heartbeat_, 1.0)) PublishHeartbeat(finishing_ ? "stopping" : "running");
  if (due(last_config_, 5.0)) PublishConfig();
  // on a clock of its own, which new versions do not put back: were it reset by each, a learner
  // publishing more often than this would never resend, and an actor whose link loses part of
  // every version would never complete one
  if (due(last_weights_resend_, config_.learner.weights_resend_s)) {
    broadcaster_.ResendWeights();
  }
  SendOwedEvaluation(false);
  if (due(last_log_, config_.learner.log_interval_s)) {
    WriteProgress();
    WriteTransport();
  }
}

void LearnerProcess::PublishWeights() {
  broadcaster_.PublishWeights(core_.PolicyWeights(), core_.metrics().steps);
  updates_at_last_weights_ = core_.metrics().updates_worker;
}

void LearnerProcess::PublishControl(ControlCommand command, const std::string& reason) {
  broadcaster_.PublishControl(command, reason, core_.metrics().steps, actors_);
  chunks_since_control_ = false;
}

void LearnerProcess::PublishHeartbeat(const char* state) {
  broadcaster_.PublishHeartbeat(state, core_.task().shape, core_.metrics().steps);
}

void LearnerProcess::PublishConfig() {
  int64_t utime = 0;
  const std::vector<uint8_t> bytes = broadcaster_.PublishConfig(&utime);
  if (!config_journaled_) {
    journal_.Write(t::ChannelName(config_.run.run_id, t::Stream::kConfig), utime, bytes);
    config_journaled_ = true;
  }
}

void LearnerProcess::WriteProgress() {
  const rl::LearnerMetrics& m = core_.metrics();
  const t::PublishRefusals refusals = transport_->refusals();
  if (auto line = refusal_report_.Poll(refusals, std::chrono::steady_clock::now())) Log(*line);
  const ProgressFigures figures =
      recorder_.WriteProgress(m, broadcaster_.version(), core_.replay().size_transitions(),
                              core_.q_manager(), refusals.total);
  journal_.Flush();

  Metrics metrics;
  metrics.utime = NowUtime();
  metrics.run_id = config_.run.run_id;
  metrics.learner_incarnation = incarnation_;
  metrics.steps = m.steps;
  metrics.episodes = recorder_.episodes();
  metrics.updates_worker = m.updates_worker;
  metrics.updates_manager = m.updates_manager;
  metrics.weights_version = broadcaster_.version();
  metrics.steps_per_s = figures.steps_per_s;
  metrics.updates_per_s = figures.updates_per_s;
  metrics.replay_size = core_.replay().size_transitions();
  metrics.lambda = m.lambda;
  metrics.q_worker = m.q_worker;
  metrics.names = {"critic_loss_worker", "critic_loss_manager", "actor_loss_worker",
                   "actor_loss_manager", "lambda_loss",         "return_mean100"};
  metrics.values = {m.critic_loss_worker, m.critic_loss_manager, m.actor_loss_worker,
                    m.actor_loss_manager, m.lambda_loss,         figures.return_mean100};
  if (config_.task.has_success) {  // a task without success has no eval_success to report
    metrics.names.push_back("eval_success");
    metrics.values.push_back(recorder_.last_eval_success());
  }
  metrics.names.insert(metrics.names.end(), {"rss_mb", "inbox_pending", "publish_refused"});
  metrics.values.insert(metrics.values.end(),
                        {figures.rss_mb, double(inbox_->pending()), double(refusals.total)});
  broadcaster_.Publish(t::Stream::kMetrics, metrics);
}

void LearnerProcess::WriteTransport() {
  recorder_.WriteTransport(incarnation_, ActorTable::Columns(), actors_.Rows(inbox_->counters()));
}

void LearnerProcess::SupersedeRowsAfterCheckpoint() {
  // what the killed incarnation wrote after its last checkpoint is not part of the run this
  // one continues: moved aside, so no step is counted twice and no file's steps go back
  const int64_t steps = core_.metrics().steps;
  const int64_t moved = recorder_.SupersedeAfter(steps);
  if (moved > 0) {
    Log(std::to_string(moved) + " rows written after step " + std::to_string(steps) +
        " by the previous incarnation moved to the *.superseded.csv files");
  }
}

void LearnerProcess::FinishRun(const std::string& why, bool run_ended) {
  if (done_) return;
  done_ = true;
  Log("finishing: " + why);
  WriteCheckpoint();
  if (run_ended) WritePolicy();
  WriteProgress();
  WriteTransport();
  recorder_.Flush();
  journal_.Flush();
  // several stops, in case one is lost
  for (int i = 0; i < 5; ++i) {
    PublishControl(ControlCommand::kStop, why);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  PublishHeartbeat("stopping");
  if (auto totals = t::RefusalReport::Totals(transport_->refusals())) Log(*totals);
  inbox_->Stop();
}

}  // namespace cher::learner
