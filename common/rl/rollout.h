#pragma once
/// @file
/// The acting loops, written once: training steps into a chunk builder, deterministic evaluation
/// episodes and whole evaluations. `cher-actor` (training, `--eval`, `--trace`) and the
/// in-process driver of the tests and benchmarks run these same loops.

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "common/envs/env.h"
#include "common/rl/chunk_builder.h"
#include "common/rl/policy.h"
#include "common/util/rng.h"

namespace cher::rl {

/// Copies an observation into the float buffer the networks read, resizing it.
void ToFloat(const std::vector<double>& in, std::vector<float>* out);

/// What one step of an episode showed, for an observer.
struct RolloutStep {
  int32_t t = 0;                        ///< step index in the episode, from 0
  std::span<const double> observation;  ///< the worker observation the step acted on
  std::span<const double> next_observation;
  std::span<const float> goal;  ///< the manager goal the worker followed (empty for TD3)
  bool period_start = false;    ///< the manager chose `goal` at this step
  const envs::StepOutcome* outcome = nullptr;
};

/// How an episode ended.
struct RolloutEpisode {
  double ret = 0.0;
  int32_t length = 0;
  bool truncated = false;  ///< cut by the horizon or a simulator fault (not a terminal state)
};

/// Runs deterministic episodes of `policy` on `env`, reusing its buffers (no allocation per step).
class EvaluationRollout {
 public:
  using Observer = std::function<void(const RolloutStep&)>;

  /// Both must outlive the rollout; the policy's weights are whatever was set on it. Under a
  /// hierarchical policy the environment draws only the images its manager reads, each period's
  /// first (Environment::set_images_on_request).
  EvaluationRollout(envs::Environment* env, ActingPolicy* policy);

  /// One episode from reset seed `seed`, under the environment's current evaluation target.
  /// `rng` is only consulted by policies that draw while acting deterministically (none today).
  RolloutEpisode Run(uint64_t seed, Rng& rng, const Observer& observer = {});

 private:
  envs::Environment* env_;
  ActingPolicy* policy_;
  envs::Observation obs_, next_;
  std::vector<float> obs_f_, ctx_f_, next_f_, action_f_;
  std::vector<double> action_d_;
};

/// How an evaluation went: every target's episodes together.
struct EvaluationResult {
  double success_rate = 0.0;  ///< mean of the environment's "success" at each episode's end
  double average_return = 0.0;
  int episodes = 0;
};

/// Runs `episodes_per_target` deterministic episodes of `policy` under each of the environment's
/// evaluation targets (or of its training distribution when it has none), each from reset seed
/// rng.NextU64() in order, then puts the training distribution back. `on_episode(target, episode)`
/// sees each episode as it ends, the environment still showing its last step (target −1 without
/// targets). @throws cher::Error when the environment reports no "success" value.
EvaluationResult Evaluate(
    envs::Environment* env, ActingPolicy* policy, int episodes_per_target, Rng& rng,
    const std::function<void(int target, const RolloutEpisode&)>& on_episode = {});

/// What one training step did.
struct TrainingStep {
  bool chunk_full = false;        ///< the builder's chunk is full: hand it over, then Clear it
  bool episode_ended = false;     ///< this step ended an episode (the next one has been reset)
  int64_t episode_index = 0;      ///< the episode this step belonged to
  RolloutEpisode episode;         ///< when episode_ended: how it went
  std::string truncation_reason;  ///< when episode_ended by truncation: the environment's reason
};

/// The training loop, one step at a time: act (random or with exploration noise), step the
/// environment, record the transition into the chunk builder; an episode that ended is reset at
/// the next step, so that when Step returns the environment still shows the step it made (its
/// info() is the episode's end). The caller decides the mode and what to do with full chunks and
/// ended episodes. `rng` gives, in order, each episode's reset seed and the policy's draws while
/// acting.
class TrainingRollout {
 public:
  /// All three must outlive the rollout; the policy acts with whatever weights are set on it.
  /// Under a hierarchical policy the environment draws only the images the manager and the
  /// replay read: each period's first and its last next image; the chunk's others are zero
  /// (Environment::set_images_on_request).
  TrainingRollout(envs::Environment* env, ActingPolicy* policy, ChunkBuilder* builder);

  /// One environment step, after resetting the environment (seed drawn from `rng`) when no
  /// episode is under way: at the first step and after each episode's end. Allocates nothing,
  /// except a truncation reason's text.
  TrainingStep Step(ActMode mode, Rng& rng);

  int64_t episodes() const { return episodes_; }  ///< episodes ended so far

 private:
  envs::Environment* env_;
  ActingPolicy* policy_;
  ChunkBuilder* builder_;
  envs::Observation obs_, next_;
  std::vector<float> obs_f_, ctx_f_, next_f_, next_ctx_f_, action_f_;
  std::vector<double> action_d_;
  bool needs_reset_ = true;
  int64_t episodes_ = 0;
  int32_t episode_step_ = 0;
  double episode_return_ = 0.0;
};

}  // namespace cher::rl
