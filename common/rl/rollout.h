#pragma once
/// @file
/// One deterministic evaluation episode: the loop the evaluation actor, the in-process driver and
/// `cher-actor --trace` share, with an optional look at every step.

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "common/envs/env.h"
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

  /// Both must outlive the rollout; the policy's weights are whatever was set on it.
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

}  // namespace cher::rl
