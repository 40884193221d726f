#pragma once
/// @file
/// Runs acting and learning in one process: cher-actor's acting loop (rl::TrainingRollout,
/// rl::Evaluate) feeding the learner core chunk by chunk, the way actors and learner do over LCM.
/// Used only by tests and benchmarks.

#include <functional>
#include <vector>

#include "common/envs/env.h"
#include "common/rl/learner_core.h"
#include "common/rl/policy.h"

namespace cher::support {

/// Options of the in-process driver.
struct DriverConfig {
  int64_t total_steps = 10000;  ///< environment steps to act
  int chunk_steps = 50;         ///< steps per chunk handed to the learner
  int64_t eval_every = 2000;    ///< steps between evaluations (0: none)
  int eval_episodes = 10;       ///< deterministic episodes per evaluation target
  uint64_t seed = 1;            ///< acting seed (episode seeds, exploration noise)
  rl::ExplorationConfig exploration;
};

/// One evaluation.
struct EvalPoint {
  int64_t steps = 0;
  double success_rate = 0.0;
  double average_return = 0.0;
};

/// What a run produced.
struct DriverResult {
  std::vector<EvalPoint> curve;
  int64_t steps = 0;
  int64_t updates = 0;
  int64_t episodes = 0;
  double wall_s = 0.0;
};

/// Acts in `train_env` with the learner's newest policies, feeds the learner chunk by chunk and
/// evaluates in `eval_env`.
class InProcessDriver {
 public:
  InProcessDriver(envs::Environment* train_env, envs::Environment* eval_env,
                  rl::LearnerCore* learner, const DriverConfig& config);

  /// Runs config.total_steps steps; `on_eval` sees each evaluation as it happens.
  DriverResult Run(const std::function<void(const EvalPoint&)>& on_eval = {});

  /// Deterministic evaluation of the learner's current policies over every evaluation target
  /// (or the training distribution when the task has none).
  EvalPoint Evaluate(int64_t steps);

 private:
  envs::Environment* train_env_;
  envs::Environment* eval_env_;
  rl::LearnerCore* learner_;
  DriverConfig config_;
  Rng rng_;
};

}  // namespace cher::support
