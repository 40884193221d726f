#pragma once
/// @file
/// A hash of every network parameter of a learner (networks, targets and λ), to compare two
/// learners bit for bit: `cher-learner --replay` writes it, `cher-inspect params CKPT` prints it.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common/rl/learner_core.h"

namespace cher::rl {

/// Per-network FNV-1a 64 hashes of the parameter bytes, in a fixed order (worker actor, critics
/// and targets, then the manager's, then λ), and their combined hash.
struct ParamsHash {
  std::vector<std::pair<std::string, uint64_t>> nets;
  uint64_t all = 0;
  int64_t num_params = 0;
};

/// Hashes the parameters of `core`.
ParamsHash HashParams(LearnerCore& core);

/// "params 0123456789abcdef (N values)" and one line per network.
std::string ToText(const ParamsHash& hash);

}  // namespace cher::rl
