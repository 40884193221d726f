// Helpers for the tests in tests/common/rl.
#include "tests/common/rl/test_chunks.h"

#include "common/rl/chunk_builder.h"
#include "common/rl/point_task.h"
#include "common/rl/policy.h"

namespace cher::rl::testing {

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

std::vector<TransitionChunk> PointChunks(int count, int steps, int actor_id, int64_t incarnation,
                                         bool hierarchical, uint64_t seed, int meta_period) {
  PointTask env;
  RlConfig config = SmallConfig(hierarchical ? Algo::kCher : Algo::kTd3);
  config.meta_period = meta_period;
  const TaskSpec task = TaskFromSpec(env.spec(), config.algo);
  ActingPolicy policy(config, task, ExplorationConfig{});
  TransitionChunk header;
  header.run_id = "test";
  header.actor_id = actor_id;
  header.actor_incarnation = incarnation;
  header.env_name = env.spec().name;
  header.obs_dim = task.shape.obs_dim;
  header.context_dim = task.shape.context_dim;
  header.goal_dim = task.shape.goal_dim;
  header.action_dim = task.shape.action_dim;
  ChunkBuilder builder(header, env.spec().info_names, steps);
  Rng rng(seed);
  envs::Observation obs = envs::Observation::For(env.spec());
  envs::Observation next = envs::Observation::For(env.spec());
  env.Reset(rng.NextU64(), &obs);
  policy.BeginEpisode();
  std::vector<TransitionChunk> chunks;
  int64_t episode = 0;
  int step_in_episode = 0;
  while (static_cast<int>(chunks.size()) < count) {
    const std::vector<float> o(obs.worker.begin(), obs.worker.end());
    const std::vector<float> c(obs.context.begin(), obs.context.end());
    std::vector<float> a(2);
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
    if (builder.Add(r)) {
      chunks.push_back(builder.chunk());
      builder.Clear();
    }
    policy.Advance(o.data(), n.data());
    if (out.done || out.truncated) {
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

}  // namespace cher::rl::testing
