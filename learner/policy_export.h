#pragma once
/// @file
/// `cher-learner --write-policy RUN_DIR`: the kept policy (policy.ckpt) of a finished run that
/// ended before learners kept one, from its final checkpoint.

#include <cstdint>
#include <string>

namespace cher::learner {

/// Writes RUN_DIR/policy.ckpt from the run's newest good checkpoint. @returns the steps of the
/// policy kept. @throws cher::Error when the run is unfinished (no summary.json), already keeps
/// a policy, has no usable checkpoint, or its checkpoint is of another run or other settings.
int64_t WritePolicyFromCheckpoint(const std::string& run_dir);

}  // namespace cher::learner
