#pragma once
/// @file
/// The one conformance suite every environment runs (shapes, images included, bounds, seeded
/// determinism, finite values over long random rollouts, reset after done). An environment's test
/// calls RunConformance with a factory and a step budget.

#include <functional>
#include <memory>

#include "common/envs/env.h"

namespace cher::envs::testing {

/// Makes a fresh environment instance.
using EnvFactory = std::function<std::unique_ptr<Environment>()>;

/// How much of the suite to run: long rollouts cost simulator time.
struct ConformanceBudget {
  int determinism_steps = 200;  ///< steps compared between two same-seed runs
  int random_steps = 3000;      ///< steps of the random rollout checked for finite values
};

/// Runs every conformance check on environments from `make`, reporting failures through
/// GoogleTest (call it inside a TEST).
void RunConformance(const EnvFactory& make, const ConformanceBudget& budget = {});

}  // namespace cher::envs::testing
