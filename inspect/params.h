#pragma once
/// @file
/// A hash of every network parameter of a learner (networks, targets and λ), to compare two
/// learners bit for bit: `cher-inspect params CKPT` and `cher-learner --replay` print it.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common/config/run_config.h"
#include "common/rl/learner_core.h"

namespace cher::inspect {

/// Per-network FNV-1a 64 hashes of the parameter bytes, in a fixed order (worker actor, critics
/// and targets, then the manager's, then λ), and their combined hash.
struct ParamsHash {
  std::vector<std::pair<std::string, uint64_t>> nets;
  uint64_t all = 0;
  int64_t num_params = 0;
};

/// Hashes the parameters of `core`.
ParamsHash HashParams(rl::LearnerCore& core);

/// "params 0123456789abcdef (N values)" and one line per network.
std::string ToText(const ParamsHash& hash);

/// Loads a learner checkpoint (checkpoints/latest.ckpt) for the resolved `config` and hashes it.
/// @throws cher::Error when the file cannot be read or does not fit the config.
ParamsHash HashCheckpoint(const std::string& path, const config::RunConfig& config);

}  // namespace cher::inspect
