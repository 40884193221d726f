// Helpers for the tests in tests/common/rl.
#include "tests/common/rl/test_chunks.h"

#include <algorithm>
#include <cstdio>

#include "common/rl/chunk_builder.h"
#include "common/rl/policy.h"
#include "support/inprocess_driver.h"
#include "support/point_task.h"

namespace cher::rl::testing {
using support::DriverConfig;
using support::DriverResult;
using support::EvalPoint;
using support::InProcessDriver;
using support::PointTask;

double TrainOnPointTask(Algo algo, int64_t steps, nn::Precision precision) {
  RlConfig config;
  config.algo = algo;
  config.worker.precision = precision;
  config.manager.precision = precision;
  config.seed = 5;
  config.worker.hidden = {64, 64};
  config.manager.hidden = {64, 64};
  config.batch_size = 128;
  config.learning_starts = 1000;
  config.lambda = 0.01;        // cher only
  config.hac_threshold = 0.1;  // hac only: PointTask moves at most 0.1 per step
  PointTask train_env, eval_env;
  LearnerCore learner(config, TaskFromSpec(train_env.spec(), algo));
  DriverConfig driver_config;
  driver_config.total_steps = steps;
  driver_config.eval_every = steps / 10;
  driver_config.eval_episodes = 10;
  driver_config.exploration.random_steps = 1000;  // shortened through config for the test
  InProcessDriver driver(&train_env, &eval_env, &learner, driver_config);
  const DriverResult result = driver.Run([algo](const EvalPoint& p) {
    std::printf("curve %s steps=%lld success=%.2f return=%.2f\n", AlgoName(algo),
                static_cast<long long>(p.steps), p.success_rate, p.average_return);
  });
  std::printf("%s: %lld steps, %lld updates, %.1f s\n", AlgoName(algo),
              static_cast<long long>(result.steps), static_cast<long long>(result.updates),
              result.wall_s);
  double best_late = 0.0;
  for (size_t i = result.curve.size() - 3; i < result.curve.size(); ++i) {
    best_late = std::max(best_late, result.curve[i].success_rate);
  }
  return best_late;
}

RlConfig SmallConfig(Algo algo) {
  RlConfig config;
  config.algo = algo;
  config.seed = 11;
  config.batch_size = 16;
  config.learning_starts = 64;
  config.buffer_transitions = 5000;
  config.worker.hidden = {32, 32};
  config.manager.hidden = {32, 32};
  return config;
}

std::vector<TransitionChunk> RandomChunks(envs::Environment& env, Algo algo, int count, int steps,
                                          const ChunkOptions& options) {
  RlConfig config = SmallConfig(algo);
  config.meta_period = options.meta_period;
  const TaskSpec task = TaskFromSpec(env.spec(), config.algo);
  ActingPolicy policy(config, task, ExplorationConfig{});
  TransitionChunk header;
  header.run_id = "test";
  header.actor_id = options.actor_id;
  header.actor_incarnation = options.incarnation;
  header.env_name = env.spec().name;
  header.obs_dim = task.shape.obs_dim;
  header.context_dim = task.shape.context_dim;
  header.goal_dim = task.shape.goal_dim;
  header.action_dim = task.shape.action_dim;
  ChunkBuilder builder(header, env.spec().info_names, steps);
  Rng rng(options.seed);
  envs::Observation obs = envs::Observation::For(env.spec());
  envs::Observation next = envs::Observation::For(env.spec());
  env.Reset(rng.NextU64(), &obs);
  policy.BeginEpisode();
  std::vector<TransitionChunk> chunks;
  int64_t episode = 0;
  int step_in_episode = 0;
  while (static_cast<int>(chunks.size()) < count) {
    if (options.before_step) options.before_step(step_in_episode, &obs);
    const std::vector<float> o(obs.worker.begin(), obs.worker.end());
    const std::vector<float> c(obs.context.begin(), obs.context.end());
    std::vector<float> a(task.shape.action_dim);
    const bool start = policy.Act(o.data(), c.data(), ActMode::kRandom, rng, a.data());
    const envs::StepOutcome out = env.Step(std::vector<double>(a.begin(), a.end()), &next);
    const std::vector<float> n(next.worker.begin(), next.worker.end());
    const std::vector<float> nc(next.context.begin(), next.context.end());
    StepRecord r;
    r.obs = o.data();
    r.next_obs = n.data();
    r.context = c.data();
    r.next_context = nc.data();
    r.goal = policy.goal().data();
    r.action = a.data();
    r.reward = static_cast<float>(out.reward);
    r.episode_step = step_in_episode++;
    r.episode_index = episode;
    r.period_start = start;
    r.done = out.done;
    r.truncated = out.truncated;
    r.info = env.info().data();
    const bool episode_ends = out.done || out.truncated;
    if (builder.Add(r) || (episode_ends && options.chunk_ends_with_episode)) {
      chunks.push_back(builder.chunk());
      builder.Clear();
    }
    policy.Advance(o.data(), n.data());
    if (episode_ends) {
      env.Reset(rng.NextU64(), &obs);
      policy.BeginEpisode();
      ++episode;
      step_in_episode = 0;
    } else {
      std::swap(obs, next);
    }
  }
  return chunks;
}

std::vector<TransitionChunk> PointChunks(int count, int steps, int actor_id, int64_t incarnation,
                                         bool hierarchical, uint64_t seed, int meta_period) {
  PointTask env;
  ChunkOptions options;
  options.actor_id = actor_id;
  options.incarnation = incarnation;
  options.seed = seed;
  options.meta_period = meta_period;
  return RandomChunks(env, hierarchical ? Algo::kCher : Algo::kTd3, count, steps, options);
}

}  // namespace cher::rl::testing
