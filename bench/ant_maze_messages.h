#pragma once
/// @file
/// The messages a real Ant Maze CHER run sends, for the suites that move them: its resolved
/// config and a chunk of its shape.

#include <string>

#include "common/config/run_config.h"
#include "common/messages/messages.h"

namespace cher::bench {

/// The shipped Ant Maze CHER run under `run_id`, resolved against the real environment: its
/// dimensions, chunk size and networks are the ones a real run sends.
config::RunConfig AntMazeConfig(const std::string& run_id);

/// A chunk of the run's shape: chunk_steps steps of every field (random values in [-1, 1], a
/// period start every 10 steps), the environment's info names.
TransitionChunk PrototypeChunk(const config::RunConfig& config);

}  // namespace cher::bench
