#pragma once
/// @file
/// The acting networks of a trained run, for the commands that replay its policy
/// (`cher-actor --trace`, `--video`, `--final-eval`): from a run's checkpoint, or from its kept
/// policy (policy.ckpt, common/rl/policy_file.h), which stands alone.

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

/// A policy and the config of the run it comes from.
struct RunPolicy {
  config::RunConfig config;
  CheckpointedPolicy policy;
};

/// The config of the run `source` names: a policy file's own, or a run directory's config.toml.
/// @throws cher::Error when `source` is neither, or the config cannot be read.
config::RunConfig RunConfigOf(const std::string& source);

/// The policy `source` names: a policy file alone (its config inside it), or a run directory,
/// whose `checkpoint` (a checkpoint or a policy file) when given, else its newest good
/// checkpoint, else its policy.ckpt (a committed run keeps only that).
/// @throws cher::Error naming what was tried and why each was refused, and when a policy file
/// of another run is given for a run directory.
RunPolicy LoadRunPolicy(const std::string& source, const std::string& checkpoint);

}  // namespace cher::actor
