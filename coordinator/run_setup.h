#pragma once
/// @file
/// A run's configuration from its layers (DESIGN.md §4): the shipped configs/<env>-<algo>.toml,
/// then --config, then the command-line flags, then --set overrides. Each file is checked on its
/// own first, so an unknown key or a wrong type names the file it is in; λ and δ are one choice,
/// so a layer that sets one drops the other from the layers below.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/config/run_config.h"
#include "common/envs/env.h"

namespace cher::coordinator {

/// What `train` was told, besides where to write and how to supervise.
struct TrainRequest {
  std::string config_file;  ///< --config (optional)
  std::optional<std::string> env;
  std::optional<std::string> algo;
  std::optional<uint64_t> seed;
  std::optional<double> lambda;
  std::optional<double> delta;
  std::optional<double> coop_ratio;  ///< with `reference`: δ = (1 − ρ)·J of the reference runs
  std::string reference;             ///< an HRL run directory or a directory of them
  std::optional<int> actors;
  std::optional<int64_t> steps;
  std::vector<std::string> sets;  ///< "section.key=value" (value in TOML syntax, or a bare string)
};

/// Gives an environment's facts; the default builds the environment from the registry.
using SpecProvider =
    std::function<envs::EnvSpec(const std::string& env, const envs::EnvOptions& options)>;

/// The spec of `env` built by cher::envs::MakeEnvironment.
envs::EnvSpec RegistrySpec(const std::string& env, const envs::EnvOptions& options);

/// The shipped configs directory: $CHER_CONFIGS_DIR, else <repo>/configs found from this
/// executable (build/bin/../../configs), else ./configs. @throws cher::Error when none exists.
std::string FindConfigsDir();

/// The layered, resolved configuration (run_id and port not yet set).
/// @throws cher::Error naming key and file for unknown keys, wrong types, both λ and δ, an
/// unknown environment or algorithm, or a missing reference.
config::RunConfig ResolveTrainConfig(const TrainRequest& request, const std::string& configs_dir,
                                     const SpecProvider& specs);

/// J of the HRL reference: progress.csv's q_worker averaged over the last 10 % of each run's
/// steps, then over the runs. `reference` is one run directory, or a directory whose immediate
/// subdirectories are runs; only runs with algo "hrl" and environment `env` count.
/// @throws cher::Error when no such run has q_worker values.
double ReferenceJ(const std::string& reference, const std::string& env);

/// J of one progress.csv (mean q_worker over rows whose steps are at least 90 % of the last
/// row's); nullopt when no finite q_worker value is there.
std::optional<double> FinalQWorker(const std::string& progress_csv);

}  // namespace cher::coordinator
