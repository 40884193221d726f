#pragma once
/// @file
/// Environments by name.

#include <memory>
#include <string>
#include <vector>

#include "common/envs/env.h"

namespace cher::envs {

/// The registered names, sorted: point-maze, ant-maze, ant-four-rooms, ant-gather,
/// visual-ant-maze, ring, highway.
std::vector<std::string> EnvironmentNames();

/// Builds environment `name` with `options`.
/// @throws cher::Error for an unknown name (listing the known ones) or a bad option.
std::unique_ptr<Environment> MakeEnvironment(const std::string& name,
                                             const EnvOptions& options = {});

}  // namespace cher::envs
