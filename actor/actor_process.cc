#include "actor/actor_process.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <thread>

#include "common/envs/registry.h"
#include "common/rl/eval_grid.h"
#include "common/rl/rollout.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/transport/frame_fit.h"
#include "common/util/check.h"
#include "common/util/process.h"

namespace cher::actor {

namespace t = cher::transport;

std::atomic<bool> ActorProcess::stop_requested_{false};

namespace {

// The environment's facts must be the ones the config was resolved with.
void CheckTask(const envs::EnvSpec& env, const envs::EnvSpec& task) {
  CHER_THROW_UNLESS(
      env.name == task.name && env.obs_dim == task.obs_dim && env.context_dim == task.context_dim &&
          env.action_dim() == task.action_dim() && env.goal_indices == task.goal_indices &&
          env.goal_mode == task.goal_mode,
      "environment '", env.name, "' (obs ", env.obs_dim, ", context ", env.context_dim, ", action ",
      env.action_dim(), ", goal ", env.goal_dim(), ") differs from the config's [task] '",
      task.name, "' (obs ", task.obs_dim, ", context ", task.context_dim, ", action ",
      task.action_dim(), ", goal ", task.goal_dim(), "): resolve the config again");
}

}  // namespace

ActorProcess::ActorProcess(const config::RunConfig& config, int actor_id, bool eval,
                           t::Transport* transport)
    : config_(config),
      actor_id_(eval ? -1 : actor_id),
      eval_(eval),
      incarnation_(NewIncarnation()),
      config_hash_(config::ConfigHash(config)),
      env_(envs::MakeEnvironment(config.run.env, config.env)),
      task_(config::TaskOf(config)),
      transport_(transport),
      reassembler_(t::WeightsReassembler::Options{}),
      policy_(config.algo, task_, config.exploration),
      rng_(config.run.seed, eval ? rl::kEvalStream : static_cast<uint64_t>(actor_id) + 1) {
  CheckTask(env_->spec(), config.task);
  t::SubscribeOptions weights_options;
  // several weights versions of fragments between two polls
  weights_options.queue_capacity =
      t::WeightsQueueCapacity(config.learner.weights_fragment_bytes, config.run.lcm_url);
  // the eval actor plays only the policies the learner owes evaluations on the run's grid
  transport_->Subscribe(
      t::ChannelName(config.run.run_id, eval ? t::Stream::kEvalWeights : t::Stream::kWeights),
      [this](const std::string&, std::span<const uint8_t> bytes) { OnWeights(bytes); },
      weights_options);
  t::SubscribeOptions options;
  options.queue_capacity = 512;
  transport_->Subscribe(
      t::ChannelName(config.run.run_id, t::Stream::kControl),
      [this](const std::string&, std::span<const uint8_t> bytes) { OnControl(bytes); }, options);
  TransitionChunk header = config::ChunkHeaderOf(config);
  header.actor_id = actor_id_;
  header.actor_incarnation = incarnation_;
  header.image_bytes = env_->spec().image_bytes();
  header.info_names = env_->spec().info_names;
  // on a LAN, chunks of one frame each: a chunk of several is lost whole with any of them
  const int chunk_steps =
      t::ChunkStepsForUrl(header, config.actor.chunk_steps, config.run.lcm_url,
                          t::ChannelName(config.run.run_id, t::Stream::kTransitions));
  builder_ = std::make_unique<rl::ChunkBuilder>(header, env_->spec().info_names, chunk_steps);
  last_control_time_ = last_heartbeat_ = Clock::now();
  Log(std::string(eval ? "eval actor" : "actor " + std::to_string(actor_id)) + ", incarnation " +
      std::to_string(incarnation_) + ", env " + config.run.env + ", on " + transport_->url());
  if (!eval && chunk_steps != config.actor.chunk_steps) {
    Log("chunks of " + std::to_string(builder_->chunk_steps()) +
        " steps, one Ethernet frame each (actor.chunk_steps " +
        std::to_string(config.actor.chunk_steps) + " on a ttl=0 URL)");
  }
}

void ActorProcess::Log(const std::string& line) const {
  if (eval_) {
    std::fprintf(stderr, "[eval] %s\n", line.c_str());
  } else {
    std::fprintf(stderr, "[actor %d] %s\n", actor_id_, line.c_str());
  }
}

void ActorProcess::OnWeights(std::span<const uint8_t> bytes) {
  t::Expectations expect;
  expect.run_id = config_.run.run_id;
  auto fragment = t::Decode<WeightsFragment>(bytes, expect);
  if (!fragment) {
    if (rejected_messages_++ == 0) Log("rejected a weights fragment: " + fragment.error().message);
    return;
  }
  if (auto version = reassembler_.Add(fragment.value())) {
    if (eval_) {
      eval_request_ = std::move(*version);  // played once the evaluation in hand is done
      return;
    }
    weights_ = std::move(*version);
    weights_applied_ = false;
  }
}

void ActorProcess::OnControl(std::span<const uint8_t> bytes) {
  t::Expectations expect;
  expect.run_id = config_.run.run_id;
  auto control = t::Decode<Control>(bytes, expect);
  if (!control) {
    if (rejected_messages_++ == 0) Log("rejected a control message: " + control.error().message);
    return;
  }
  control_ = std::move(control).value();
  last_control_time_ = Clock::now();
}

void ActorProcess::Poll(int timeout_ms) {
  // the first wait may block; then drain whatever else is queued without waiting
  if (!transport_->HandleTimeout(timeout_ms)) return;
  for (int i = 0; i < 1000 && transport_->HandleTimeout(0); ++i) {
  }
}

void ActorProcess::MaybeHeartbeat(const char* state, bool force) {
  const auto now = Clock::now();
  if (!force &&
      now - last_heartbeat_ < std::chrono::duration<double>(config_.actor.heartbeat_period_s)) {
    return;
  }
  last_heartbeat_ = now;
  Heartbeat hb;
  hb.utime = NowUtime();
  hb.run_id = config_.run.run_id;
  hb.role = eval_ ? "eval" : "actor";
  hb.actor_id = actor_id_;
  hb.incarnation = incarnation_;
  hb.pid = static_cast<int32_t>(::getpid());
  hb.hostname = HostName();
  hb.state = state;
  hb.env_name = config_.run.env;
  hb.config_hash = config_hash_;
  hb.obs_dim = task_.shape.obs_dim;
  hb.context_dim = task_.shape.context_dim;
  hb.goal_dim = task_.shape.goal_dim;
  hb.action_dim = task_.shape.action_dim;
  hb.steps = builder_->actor_steps();
  hb.weights_version = weights_ ? weights_->version : -1;
  hb.rss_mb = ResidentMb();
  transport_->Publish(t::ChannelName(config_.run.run_id, t::Stream::kHeartbeat), t::Encode(hb));
  // the refused sends, at the heartbeat's cadence and the report's bounded rate: a refused chunk
  // reaches the learner's transport.csv as lost, the rest only this log
  if (auto line = refusal_report_.Poll(transport_->refusals(), now)) Log(*line);
}

int64_t ActorProcess::CreditLimit() const {
  for (size_t i = 0; i < control_->actor_ids.size(); ++i) {
    if (control_->actor_ids[i] == actor_id_ && control_->actor_incarnations[i] == incarnation_) {
      return control_->credit_steps[i];
    }
  }
  // not yet heard by the learner: the window a new actor gets
  return config_.learner.credit_steps;
}

std::optional<int> ActorProcess::CheckLearner() {
  if (stop_requested_ || stop_) {
    Log("stopping on request");
    return 0;
  }
  if (Clock::now() - last_control_time_ >
      std::chrono::duration<double>(config_.actor.learner_timeout_s)) {
    Log("the learner has been silent for " + std::to_string(config_.actor.learner_timeout_s) +
        " s; exiting");
    return 1;
  }
  if (control_ && control_->command == ControlCommand::kStop) {
    Log("learner says stop: " + control_->reason);
    return 0;
  }
  if (control_ && !eval_ && CreditLimit() < 0) {
    Log("the learner rejected this actor: its config does not match the learner's (the learner's "
        "log names the difference)");
    return 2;
  }
  return std::nullopt;
}

bool ActorProcess::WaitForLearner() {
  // publish nothing until a learner of this run answers
  while (!control_) {
    if (stop_requested_ || stop_) return false;
    if (Clock::now() - last_control_time_ >
        std::chrono::duration<double>(config_.actor.learner_timeout_s)) {
      Log("no learner answered within " + std::to_string(config_.actor.learner_timeout_s) + " s");
      return false;
    }
    MaybeHeartbeat("starting");
    Poll(100);
  }
  return true;
}

int ActorProcess::Run() {
  MaybeHeartbeat("starting", true);
  if (!WaitForLearner()) return stop_requested_ || stop_ ? 0 : 1;
  const int code = eval_ ? RunEval() : RunTraining();
  const t::ReassemblyStats& w = reassembler_.stats();
  // the cost of a step while acting (policy, simulator, chunk), without the waits for credit: what
  // the processes beside this one (a learner's threads) take from it shows here
  const int64_t steps = builder_->actor_steps();
  char acting[64] = "";
  if (!eval_ && steps > 0) {
    std::snprintf(
        acting, sizeof acting, " (acting %.2f us a step)",
        std::chrono::duration<double, std::micro>(acting_).count() / static_cast<double>(steps));
  }
  Log("exit " + std::to_string(code) + ": " + std::to_string(steps) + " steps" + acting +
      ", weights versions completed " + std::to_string(w.versions_completed) + ", dropped " +
      std::to_string(w.versions_dropped) + ", stale fragments " +
      std::to_string(w.stale_fragments) + ", rejected fragments " +
      std::to_string(w.rejected_fragments) + ", rejected messages " +
      std::to_string(rejected_messages_) +
      (reassembler_.last_problem().empty() ? ""
                                           : "; last problem: " + reassembler_.last_problem()));
  if (auto totals = t::RefusalReport::Totals(transport_->refusals())) Log(*totals);
  return code;
}

void ActorProcess::PublishChunk() {
  if (builder_->empty()) return;
  builder_->set_utime(NowUtime());
  transport_->Publish(t::ChannelName(config_.run.run_id, t::Stream::kTransitions),
                      t::Encode(builder_->chunk()));
  builder_->Clear();
}

void ActorProcess::PublishEpisode(int64_t episode_index, int32_t length, double ret, bool truncated,
                                  int target_index, bool is_eval) {
  const envs::EnvSpec& spec = env_->spec();
  EpisodeSummary summary;
  summary.utime = NowUtime();
  summary.run_id = config_.run.run_id;
  summary.actor_id = actor_id_;
  summary.actor_incarnation = incarnation_;
  summary.is_eval = is_eval;
  summary.episode_index = episode_index;
  summary.learner_incarnation = weights_ ? weights_->learner_incarnation : 0;
  summary.weights_version = weights_ ? weights_->version : -1;
  summary.learner_steps = weights_ ? weights_->learner_steps : 0;
  summary.actor_steps = builder_->actor_steps();
  summary.length = length;
  summary.episode_return = ret;
  const auto info = env_->info();
  const int success = spec.info_index("success");
  summary.success = success >= 0 && info[success] > 0.5;
  summary.truncated = truncated;
  summary.target_index = target_index;
  for (size_t i = 0; i < spec.info_names.size(); ++i) {
    if (static_cast<int>(i) == success) continue;
    summary.info_names.push_back(spec.info_names[i]);
    summary.info.push_back(info[i]);
  }
  transport_->Publish(t::ChannelName(config_.run.run_id, t::Stream::kEpisodes), t::Encode(summary));
}

int ActorProcess::RunTraining() {
  rl::TrainingRollout rollout(env_.get(), &policy_, builder_.get());
  for (;;) {
    Poll(0);
    if (auto code = CheckLearner()) {
      PublishChunk();
      MaybeHeartbeat("stopping", true);
      return *code;
    }
    if (weights_ && !weights_applied_) {
      policy_.SetWeights(*weights_);
      builder_->set_weights(weights_->learner_incarnation, weights_->version);
      weights_applied_ = true;
    }
    // flow control: pause when told, and never run further ahead than the credit
    if (control_->command == ControlCommand::kPause || builder_->actor_steps() >= CreditLimit()) {
      if (control_->command == ControlCommand::kPause) PublishChunk();
      MaybeHeartbeat("waiting");
      Poll(5);
      continue;
    }
    MaybeHeartbeat("running");

    const bool random = !weights_ || control_->learner_steps < config_.exploration.random_steps;
    const Clock::time_point acting_from = Clock::now();
    const rl::TrainingStep step =
        rollout.Step(random ? rl::ActMode::kRandom : rl::ActMode::kNoisy, rng_);
    acting_ += Clock::now() - acting_from;
    if (step.chunk_full) PublishChunk();
    if (!step.episode_ended) continue;
    // the environment still shows the episode's last step: the summary reads its info
    if (step.episode.truncated && step.truncation_reason != "horizon") {
      Log("episode " + std::to_string(step.episode_index) +
          " truncated: " + step.truncation_reason);
    }
    PublishEpisode(step.episode_index, step.episode.length, step.episode.ret,
                   step.episode.truncated, -1, false);
  }
}

void ActorProcess::Evaluate(const WeightsVersion& weights) {
  const envs::EnvSpec& spec = env_->spec();
  rl::ActingPolicy policy(config_.algo, task_, config_.exploration);
  policy.SetWeights(weights);
  weights_ = weights;  // what the episode summaries name
  // the evaluation at grid step g plays the evaluation stream's block of g, whichever eval
  // actor plays it and however often: a restarted one plays the same episodes again
  const rl::EvalGrid grid{config_.eval.every_steps, config_.run.steps};
  const int targets = std::max<int>(1, static_cast<int>(spec.eval_targets.size()));
  const int64_t per_evaluation = static_cast<int64_t>(targets) * config_.eval.episodes;
  const int64_t first_draw = grid.Block(weights.learner_steps) * per_evaluation;
  Rng stream(config_.run.seed, rl::kEvalStream);
  for (int64_t i = 0; i < first_draw; ++i) stream.NextU64();
  int64_t index = 0;  // the episode's place in the block, which the learner counts by
  auto publish = [&](int target, const rl::RolloutEpisode& episode) {
    PublishEpisode(index++, episode.length, episode.ret, episode.truncated, target, true);
    Poll(0);  // keep up with LCM between episodes
    MaybeHeartbeat("running");
  };
  const rl::EvaluationResult result =
      rl::Evaluate(env_.get(), &policy, config_.eval.episodes, stream, publish);
  Log("evaluated version " + std::to_string(weights.version) + " (step " +
      std::to_string(weights.learner_steps) + "): success " + std::to_string(result.success_rate) +
      ", episodes " + std::to_string(first_draw) + ".." +
      std::to_string(first_draw + per_evaluation - 1) + " of the evaluation stream");
}

int ActorProcess::RunEval() {
  // (learner incarnation, grid step) of each evaluation played, and when it ended
  std::map<std::pair<int64_t, int64_t>, Clock::time_point> played;
  for (;;) {
    Poll(20);
    if (auto code = CheckLearner()) {
      MaybeHeartbeat("stopping", true);
      return *code;
    }
    MaybeHeartbeat("waiting");
    if (!eval_request_) continue;
    const WeightsVersion owed = std::move(*eval_request_);
    eval_request_.reset();
    // a request of an earlier learner incarnation is not this learner's to record
    if (owed.learner_incarnation != control_->learner_incarnation) continue;
    const std::pair<int64_t, int64_t> key{owed.learner_incarnation, owed.learner_steps};
    // the learner asks again only after a silence longer than this: a request that crossed the
    // end of the evaluation it asks for is not played twice
    const auto it = played.find(key);
    if (it != played.end() && Clock::now() - it->second < std::chrono::seconds(5)) continue;
    Evaluate(owed);
    played[key] = Clock::now();
    // the same request, sent again because the learner's record is incomplete, completes again
    reassembler_.ForgetCurrent();
  }
}

}  // namespace cher::actor
