#pragma once
// Chunks of real PointTask rollouts for the learning-core tests.

#include <cstdint>
#include <functional>
#include <vector>

#include "common/envs/env.h"
#include "common/messages/messages.h"
#include "common/rl/learner_core.h"

namespace cher::rl::testing {

/// How RandomChunks acts and chunks.
struct ChunkOptions {
  int actor_id = 0;
  int64_t incarnation = 1;
  uint64_t seed = 1;
  int meta_period = 10;
  /// Also ends a chunk where an episode ends (a partial chunk, as an actor flushes it).
  bool chunk_ends_with_episode = false;
  /// Called before each step with the step's index in its episode and its observation, which
  /// it may change (e.g. through a test hook of the environment).
  std::function<void(int step, envs::Observation* obs)> before_step;
};

/// `count` consecutive chunks of `steps` steps of `env` from one actor under random goals and
/// actions, as the actors' acting policy draws them during the random steps (hierarchical when
/// `algo` is).
std::vector<TransitionChunk> RandomChunks(envs::Environment& env, Algo algo, int count, int steps,
                                          const ChunkOptions& options);

/// `count` consecutive chunks of `steps` random-action steps of a PointTask from one actor, with
/// goals as a random manager would set them every `meta_period` steps (hierarchical when
/// goal_dim > 0).
std::vector<TransitionChunk> PointChunks(int count, int steps, int actor_id, int64_t incarnation,
                                         bool hierarchical, uint64_t seed, int meta_period = 10);

/// Trains `algo` on PointTask through the in-process driver ((64, 64) networks, seed 5, 1 000
/// random steps, 10 evaluations) and returns the best of the last three evaluations' success
/// rates, printing the learning curve (steps vs success) for the record. Every network multiplies
/// at `precision`.
double TrainOnPointTask(Algo algo, int64_t steps, nn::Precision precision = nn::Precision::kFp32);

/// A small config for fast tests: (32, 32) networks, batch 16, learning from 64 transitions.
RlConfig SmallConfig(Algo algo);

}  // namespace cher::rl::testing
