#include "bench/ant_maze_messages.h"

#include "common/envs/registry.h"
#include "common/util/rng.h"

namespace cher::bench {

config::RunConfig AntMazeConfig(const std::string& run_id) {
  config::RunConfig config =
      config::ParseRunConfig("[run]\nenv = \"ant-maze\"\nalgo = \"cher\"\n", "cher-bench");
  config.run.run_id = run_id;
  const auto env = envs::MakeEnvironment(config.run.env, config.env);
  config::Resolve(env->spec(), &config);
  return config;
}

TransitionChunk PrototypeChunk(const config::RunConfig& config) {
  TransitionChunk chunk = config::ChunkHeaderOf(config);
  chunk.info_names = config.task.info_names;
  chunk.Resize(config.actor.chunk_steps, static_cast<int32_t>(chunk.info_names.size()));
  Rng rng(7);
  for (auto* v : {&chunk.obs, &chunk.next_obs, &chunk.context, &chunk.next_context, &chunk.goal,
                  &chunk.action, &chunk.reward, &chunk.info}) {
    for (float& x : *v) x = static_cast<float>(rng.Uniform(-1, 1));
  }
  for (int i = 0; i < chunk.num_steps; ++i) {
    chunk.episode_step[i] = i;
    chunk.period_start[i] = i % 10 == 0;
  }
  return chunk;
}

}  // namespace cher::bench
