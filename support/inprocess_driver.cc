#include "support/inprocess_driver.h"

#include <chrono>

#include "common/rl/chunk_builder.h"
#include "common/rl/rollout.h"

namespace cher::support {

InProcessDriver::InProcessDriver(envs::Environment* train_env, envs::Environment* eval_env,
                                 rl::LearnerCore* learner, const DriverConfig& config)
    : train_env_(train_env),
      eval_env_(eval_env),
      learner_(learner),
      config_(config),
      rng_(config.seed, /*stream=*/0xac7) {}

DriverResult InProcessDriver::Run(const std::function<void(const EvalPoint&)>& on_eval) {
  const auto start = std::chrono::steady_clock::now();
  const envs::EnvSpec& spec = train_env_->spec();
  const rl::TaskSpec& task = learner_->task();
  rl::ActingPolicy policy(learner_->config(), task, config_.exploration);
  policy.SetWeights(learner_->PolicyWeights());

  TransitionChunk header;
  header.run_id = "inprocess";
  header.actor_incarnation = 1;
  header.env_name = spec.name;
  header.obs_dim = task.shape.obs_dim;
  header.context_dim = task.shape.context_dim;
  header.goal_dim = task.shape.goal_dim;
  header.action_dim = task.shape.action_dim;
  header.image_bytes = spec.image_bytes();
  rl::ChunkBuilder builder(header, spec.info_names, config_.chunk_steps);
  DriverResult result;
  auto hand_over = [&] {
    learner_->Ingest(builder.chunk());
    builder.Clear();
    result.updates += learner_->RunDueUpdates();
    policy.SetWeights(learner_->PolicyWeights());
  };

  rl::TrainingRollout rollout(train_env_, &policy, &builder);
  for (int64_t step = 0; step < config_.total_steps; ++step) {
    const rl::ActMode mode =
        step < config_.exploration.random_steps ? rl::ActMode::kRandom : rl::ActMode::kNoisy;
    if (rollout.Step(mode, rng_).chunk_full) hand_over();
    if (config_.eval_every > 0 && (step + 1) % config_.eval_every == 0) {
      const EvalPoint point = Evaluate(step + 1);
      result.curve.push_back(point);
      if (on_eval) on_eval(point);
    }
  }
  if (!builder.empty()) hand_over();
  result.steps = config_.total_steps;
  result.episodes = rollout.episodes();
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

EvalPoint InProcessDriver::Evaluate(int64_t steps) {
  rl::ActingPolicy policy(learner_->config(), learner_->task(), config_.exploration);
  policy.SetWeights(learner_->PolicyWeights());
  Rng eval_rng(config_.seed, rl::kEvalStream);
  const rl::EvaluationResult result =
      rl::Evaluate(eval_env_, &policy, config_.eval_episodes, eval_rng);
  EvalPoint point;
  point.steps = steps;
  point.success_rate = result.success_rate;
  point.average_return = result.average_return;
  return point;
}

}  // namespace cher::support
