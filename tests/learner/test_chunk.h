#pragma once
// What the learner's part tests feed: a resolved point-task config and chunks that match it.

#include <cstdint>

#include "common/config/run_config.h"
#include "common/messages/messages.h"
#include "support/point_task.h"

namespace cher::learner::testing {

/// The point task's config, resolved, on memq://, run "learner-part-test".
inline config::RunConfig PointTaskConfig() {
  config::RunConfig config;
  config.run.env = "point-task";
  config.run.run_id = "learner-part-test";
  config.run.lcm_url = "memq://";
  config::Resolve(support::PointTask().spec(), &config);
  return config;
}

/// A chunk of 10 steps from (`actor`, `incarnation`) with `config`'s run, env, hash and dimensions,
/// sequence number `seq`, the actor's step counter at `actor_steps`, acted by weights version 1.
inline TransitionChunk ChunkFor(const config::RunConfig& config, int32_t actor, int64_t incarnation,
                                int64_t seq, int64_t actor_steps = 0) {
  TransitionChunk chunk = config::ChunkHeaderOf(config);
  chunk.actor_id = actor;
  chunk.actor_incarnation = incarnation;
  chunk.seq = seq;
  chunk.actor_steps = actor_steps;
  chunk.weights_version = 1;
  chunk.Resize(10, 0);
  return chunk;
}

}  // namespace cher::learner::testing
