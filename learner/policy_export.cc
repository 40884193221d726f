#include "learner/policy_export.h"

#include <filesystem>

#include "common/config/run_config.h"
#include "common/config/run_identity.h"
#include "common/rl/checkpoint_file.h"
#include "common/rl/learner_core.h"
#include "common/rl/policy_file.h"
#include "common/util/atomic_file.h"
#include "common/util/check.h"
#include "common/util/checked_file.h"
#include "learner/checkpointing.h"

namespace cher::learner {
namespace fs = std::filesystem;

int64_t WritePolicyFromCheckpoint(const std::string& run_dir) {
  const fs::path dir(run_dir);
  CHER_THROW_UNLESS(fs::is_regular_file(dir / "config.toml"), "'", run_dir,
                    "' is not a run directory (no config.toml)");
  CHER_THROW_UNLESS(fs::exists(dir / "summary.json"), "run '", run_dir,
                    "' is not finished (no summary.json): its policy is kept when it finishes");
  const fs::path out = dir / rl::kPolicyFileName;
  CHER_THROW_UNLESS(!fs::exists(out), out.string(), " exists already");
  const config::RunConfig config = config::LoadRunConfig((dir / "config.toml").string());
  const rl::CheckpointPaths paths(run_dir);
  std::string refusals;
  const auto good = rl::FirstGoodCheckpoint({paths.latest, paths.previous}, &refusals);
  CHER_THROW_UNLESS(good.has_value(), "no usable checkpoint in ", run_dir,
                    "/checkpoints:", refusals);
  const auto& [path, file] = *good;
  if (const auto identity = file.section("run-identity")) {
    const CheckpointIdentity theirs = CheckpointIdentity::FromText(*identity, path);
    CHER_THROW_UNLESS(
        theirs.run_id == config.run.run_id && theirs.identity_hash == config::IdentityHash(config),
        path, " is a checkpoint of run ", theirs.run_id, " under other settings than ", run_dir,
        "'s config.toml");
  }
  rl::LearnerCore core(config.algo, config::TaskOf(config));
  ViewStream in(file.core());
  core.Load(in);
  WriteFileAtomically(out.string(), rl::EncodePolicyFile(rl::MakePolicyFile(
                                        core, config.run.run_id, config.run.env,
                                        config::IdentityHash(config), config::ToToml(config))));
  return core.metrics().steps;
}

}  // namespace cher::learner
