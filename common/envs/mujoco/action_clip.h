#pragma once
/// @file
/// The checks every environment applies to an incoming action.

#include <span>
#include <vector>

namespace cher::envs {

/// Writes `action` clipped to [low, high] into `out` and returns whether any value was clipped.
/// @throws cher::Error when `action` does not have low.size() values or holds a non-finite one
/// (naming the environment `env_name` and the index).
bool ClipAction(const char* env_name, std::span<const double> action,
                const std::vector<double>& low, const std::vector<double>& high,
                std::span<double> out);

}  // namespace cher::envs
