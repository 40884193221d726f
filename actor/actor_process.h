#pragma once
/// @file
/// cher-actor: steps one simulator with the newest policy weights and publishes transitions
/// (training), or evaluates pinned weights versions deterministically (--eval).

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include "common/config/run_config.h"
#include "common/envs/env.h"
#include "common/rl/chunk_builder.h"
#include "common/rl/policy.h"
#include "common/transport/refusal_report.h"
#include "common/transport/transport.h"
#include "common/transport/weights.h"

namespace cher::actor {

/// One actor process.
class ActorProcess {
 public:
  /// Builds the environment and subscribes on `transport`, which this actor's Run alone then
  /// handles. @pre `transport` outlives the actor.
  /// @throws cher::Error when the environment's facts differ from the config's [task] (naming
  /// the difference).
  ActorProcess(const config::RunConfig& config, int actor_id, bool eval,
               transport::Transport* transport);

  /// Acts until the learner says stop (0), the learner is silent too long (1), or the learner
  /// rejects this actor (2). Returns the exit code.
  int Run();

  /// Asks every actor's Run in this process to finish (from a signal handler: only sets a flag).
  static void RequestStop() { stop_requested_ = true; }
  /// Asks this actor's Run to finish, as a signal would (from any thread).
  void Stop() { stop_ = true; }

 private:
  using Clock = std::chrono::steady_clock;

  int RunTraining();
  int RunEval();
  // handles what LCM holds, waiting up to `timeout_ms` for the first message
  void Poll(int timeout_ms);
  void OnWeights(std::span<const uint8_t> bytes);
  void OnControl(std::span<const uint8_t> bytes);
  // the exit code when the learner said stop, went silent, or rejected us; nullopt to go on
  std::optional<int> CheckLearner();
  bool WaitForLearner();
  void PublishChunk();
  void PublishEpisode(int64_t episode_index, int32_t length, double ret, bool truncated,
                      int target_index, bool is_eval);
  void MaybeHeartbeat(const char* state, bool force = false);
  void Log(const std::string& line) const;
  int64_t CreditLimit() const;
  // plays the evaluation owed at grid step weights.learner_steps
  void Evaluate(const WeightsVersion& weights);

  config::RunConfig config_;
  int actor_id_;
  bool eval_;
  int64_t incarnation_;
  int64_t config_hash_;
  std::unique_ptr<envs::Environment> env_;
  rl::TaskSpec task_;
  transport::Transport* transport_;
  transport::WeightsReassembler reassembler_;
  rl::ActingPolicy policy_;
  std::optional<WeightsVersion> weights_;  // newest complete version; the eval actor's: in play
  std::optional<WeightsVersion> eval_request_;  // the eval actor's newest owed evaluation
  bool weights_applied_ = true;
  std::optional<Control> control_;
  Clock::time_point last_control_time_, last_heartbeat_;
  std::unique_ptr<rl::ChunkBuilder> builder_;
  Rng rng_;
  int64_t rejected_messages_ = 0;
  transport::RefusalReport refusal_report_;
  Clock::duration acting_{};  // time in the training loop's steps
  std::atomic<bool> stop_{false};
  static std::atomic<bool> stop_requested_;
};

}  // namespace cher::actor
