#pragma once
/// @file
/// Acting: the manager and worker policies as actors run them, with the paper's exploration
/// (uniform random for the first steps of the run, then Gaussian noise) and the goal transition
/// between the manager's decisions. Shared by cher-actor and the in-process driver.

#include <cstdint>
#include <optional>
#include <vector>

#include "common/messages/messages.h"
#include "common/nn/mlp.h"
#include "common/rl/config.h"
#include "common/rl/learner_core.h"
#include "common/util/rng.h"

namespace cher::rl {

/// How actions are explored.
/// The random stream of evaluation: an eval actor of run seed s draws each episode's reset seed
/// from Rng(s, kEvalStream), in order, so two runs of one seed evaluate on the same episodes and a
/// baseline can be evaluated on them too (cher-ring-baselines).
inline constexpr uint64_t kEvalStream = 0xe7a1;

struct ExplorationConfig {
  int64_t random_steps = 10000;  ///< run steps acted uniformly at random (shared across actors)
  double noise = 0.1;            ///< Gaussian σ as a fraction of each dimension's half-range
};

/// How one step is acted.
enum class ActMode {
  kRandom,         ///< uniform in the bounds (the run's first random_steps)
  kNoisy,          ///< policy plus clipped Gaussian noise (training)
  kDeterministic,  ///< policy only (evaluation)
};

/// The policies of one actor and the goal it is following.
class ActingPolicy {
 public:
  ActingPolicy(const RlConfig& config, const TaskSpec& task, const ExplorationConfig& exploration);

  /// Loads "worker_actor" (and "manager_actor" when hierarchical) from a weights version.
  /// @throws cher::Error when a network is missing or has the wrong size.
  void SetWeights(const WeightsVersion& weights);

  /// Starts an episode: the next Act chooses a new goal.
  void BeginEpisode() { t_ = 0; }

  /// Chooses the action for worker observation `obs`, manager extras `context` and, on a task
  /// whose manager sees a frame, that frame's bytes `image` (required there). On a period
  /// start the manager picks a goal; otherwise the goal carried by h is used. Under HAC a noisy
  /// period start is a subgoal test with probability hac_test_rate (drawn from `rng`): the
  /// worker then acts without noise for the whole period. Writes the action
  /// into `action` and returns whether this step started a period.
  bool Act(const float* obs, const float* context, ActMode mode, Rng& rng, float* action,
           const uint8_t* image = nullptr);

  /// After the environment step: carries the goal to the next observation, g ← h(s, g, s').
  void Advance(const float* obs, const float* next_obs);

  /// The goal the last Act used (goal_dim values; empty for flat TD3).
  const std::vector<float>& goal() const { return goal_; }
  /// Whether the period of the last Act is a HAC subgoal test.
  bool subgoal_tested() const { return tested_; }
  int64_t steps_in_episode() const { return t_; }
  /// Whether the next Act starts a period: the manager reads that step's image.
  bool NextActStartsPeriod() const { return t_ % config_.meta_period == 0; }
  bool hierarchical() const { return config_.hierarchical(); }

 private:
  void Explore(ActMode mode, const std::vector<float>& low, const std::vector<float>& high,
               Rng& rng, float* values) const;

  RlConfig config_;
  TaskSpec task_;
  ExplorationConfig exploration_;
  nn::Mlp worker_;
  std::optional<nn::Mlp> manager_;
  int64_t t_ = 0;
  bool tested_ = false;
  std::vector<float> goal_, next_goal_, worker_in_, manager_in_;
};

/// The actor-side network shapes, equal to the learner's (so weights fit).
nn::MlpShape WorkerActorShape(const RlConfig& config, const TaskSpec& task);
nn::MlpShape ManagerActorShape(const RlConfig& config, const TaskSpec& task);

}  // namespace cher::rl
