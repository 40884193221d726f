#pragma once
/// @file
/// The parameter hash of a learner checkpoint (`cher-inspect params CKPT`), comparable with the
/// one `cher-learner --replay` writes (common/rl/params_hash.h).

#include <string>

#include "common/config/run_config.h"
#include "common/rl/params_hash.h"

namespace cher::inspect {

/// Loads a learner checkpoint (checkpoints/latest.ckpt) for the resolved `config` and hashes it.
/// @throws cher::Error when the file cannot be read or does not fit the config.
rl::ParamsHash HashCheckpoint(const std::string& path, const config::RunConfig& config);

}  // namespace cher::inspect
