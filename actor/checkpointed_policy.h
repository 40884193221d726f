#pragma once
/// @file
/// The acting networks of a run's checkpoint, for the commands that replay a trained policy
/// (`cher-actor --trace`, `--video`).

#include <cstdint>
#include <string>

#include "common/config/run_config.h"
#include "common/messages/messages.h"

namespace cher::actor {

struct CheckpointedPolicy {
  WeightsVersion weights;
  int64_t steps = 0;  ///< environment steps the learner had taken when it wrote the checkpoint
  std::string path;
};

/// The newest checkpoint of `run_dir` that passes its checksums (latest, else previous), or
/// `checkpoint` when given. @throws cher::Error listing each file refused and why.
CheckpointedPolicy LoadPolicy(const config::RunConfig& config, const std::string& run_dir,
                              const std::string& checkpoint);

}  // namespace cher::actor
