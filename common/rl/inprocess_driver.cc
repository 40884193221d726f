#include "common/rl/inprocess_driver.h"

#include <chrono>

#include "common/rl/chunk_builder.h"
#include "common/rl/rollout.h"
#include "common/util/check.h"

namespace cher::rl {
namespace {

int SuccessIndex(const envs::EnvSpec& spec) {
  const int index = spec.info_index("success");
  CHER_THROW_UNLESS(index >= 0, "environment ", spec.name, " reports no \"success\" value");
  return index;
}

}  // namespace

InProcessDriver::InProcessDriver(envs::Environment* train_env, envs::Environment* eval_env,
                                 LearnerCore* learner, const DriverConfig& config)
    : train_env_(train_env),
      eval_env_(eval_env),
      learner_(learner),
      config_(config),
      rng_(config.seed, /*stream=*/0xac7) {}

DriverResult InProcessDriver::Run(const std::function<void(const EvalPoint&)>& on_eval) {
  const auto start = std::chrono::steady_clock::now();
  const envs::EnvSpec& spec = train_env_->spec();
  const TaskSpec& task = learner_->task();
  ActingPolicy policy(learner_->config(), task, config_.exploration);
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
  ChunkBuilder builder(header, spec.info_names, config_.chunk_steps);

  envs::Observation obs = envs::Observation::For(spec);
  envs::Observation next = envs::Observation::For(spec);
  std::vector<float> obs_f, ctx_f, next_f, next_ctx_f, action_f(task.shape.action_dim);
  std::vector<double> action_d(task.shape.action_dim);
  DriverResult result;
  int64_t episode = 0;
  int32_t episode_step = 0;
  train_env_->Reset(rng_.NextU64(), &obs);
  policy.BeginEpisode();

  auto hand_over = [&] {
    learner_->Ingest(builder.chunk());
    builder.Clear();
    result.updates += learner_->RunDueUpdates();
    policy.SetWeights(learner_->PolicyWeights());
  };

  for (int64_t step = 0; step < config_.total_steps; ++step) {
    ToFloat(obs.worker, &obs_f);
    ToFloat(obs.context, &ctx_f);
    const ActMode mode =
        step < config_.exploration.random_steps ? ActMode::kRandom : ActMode::kNoisy;
    const bool period_start =
        policy.Act(obs_f.data(), ctx_f.data(), mode, rng_, action_f.data(), obs.image.data());
    for (size_t i = 0; i < action_f.size(); ++i) action_d[i] = action_f[i];
    const envs::StepOutcome out = train_env_->Step(action_d, &next);
    ToFloat(next.worker, &next_f);
    ToFloat(next.context, &next_ctx_f);

    StepRecord record;
    record.obs = obs_f.data();
    record.next_obs = next_f.data();
    record.context = ctx_f.data();
    record.next_context = next_ctx_f.data();
    record.goal = policy.goal().data();
    record.action = action_f.data();
    record.reward = static_cast<float>(out.reward);
    record.episode_step = episode_step;
    record.episode_index = episode;
    record.period_start = period_start;
    record.subgoal_tested = policy.subgoal_tested();
    record.done = out.done;
    record.truncated = out.truncated;
    record.info = train_env_->info().data();
    record.image = obs.image.data();
    record.next_image = next.image.data();
    if (builder.Add(record)) hand_over();

    policy.Advance(obs_f.data(), next_f.data());
    ++episode_step;
    if (out.done || out.truncated) {
      ++episode;
      episode_step = 0;
      train_env_->Reset(rng_.NextU64(), &obs);
      policy.BeginEpisode();
    } else {
      std::swap(obs, next);
    }
    if (config_.eval_every > 0 && (step + 1) % config_.eval_every == 0) {
      const EvalPoint point = Evaluate(step + 1);
      result.curve.push_back(point);
      if (on_eval) on_eval(point);
    }
  }
  if (!builder.empty()) hand_over();
  result.steps = config_.total_steps;
  result.episodes = episode;
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

EvalPoint InProcessDriver::Evaluate(int64_t steps) {
  const envs::EnvSpec& spec = eval_env_->spec();
  const int success_index = SuccessIndex(spec);
  ActingPolicy policy(learner_->config(), learner_->task(), config_.exploration);
  policy.SetWeights(learner_->PolicyWeights());
  EvaluationRollout rollout(eval_env_, &policy);
  const int targets = std::max<int>(1, static_cast<int>(spec.eval_targets.size()));
  EvalPoint point;
  point.steps = steps;
  int episodes = 0;
  Rng eval_rng(config_.seed, kEvalStream);
  for (int target = 0; target < targets; ++target) {
    eval_env_->SetEvalTarget(spec.eval_targets.empty() ? -1 : target);
    for (int e = 0; e < config_.eval_episodes; ++e) {
      const RolloutEpisode episode = rollout.Run(eval_rng.NextU64(), eval_rng);
      point.success_rate += eval_env_->info()[success_index];
      point.average_return += episode.ret;
      ++episodes;
    }
  }
  eval_env_->SetEvalTarget(-1);
  point.success_rate /= episodes;
  point.average_return /= episodes;
  return point;
}

}  // namespace cher::rl
