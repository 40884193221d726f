#pragma once
// Chunks of real PointTask rollouts for the learning-core tests.

#include <vector>

#include "common/rl/learner_core.h"
#include "common/transport/messages.h"

namespace cher::rl::testing {

/// `count` consecutive chunks of `steps` random-action steps of a PointTask from one actor, with
/// goals as a random manager would set them every `meta_period` steps (hierarchical when
/// goal_dim > 0).
std::vector<TransitionChunk> PointChunks(int count, int steps, int actor_id, int64_t incarnation,
                                         bool hierarchical, uint64_t seed, int meta_period = 10);

/// A small config for fast tests: (32, 32) networks, batch 16, learning from 64 transitions.
RlConfig SmallConfig(Algo algo);

}  // namespace cher::rl::testing
