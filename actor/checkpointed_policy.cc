#include "actor/checkpointed_policy.h"

#include <filesystem>
#include <optional>
#include <vector>

#include "common/rl/checkpoint_file.h"
#include "common/rl/learner_core.h"
#include "common/rl/policy_file.h"
#include "common/util/check.h"
#include "common/util/checked_file.h"

namespace cher::actor {
namespace fs = std::filesystem;

CheckpointedPolicy LoadPolicy(const config::RunConfig& config, const std::string& run_dir,
                              const std::string& checkpoint) {
  const rl::CheckpointPaths paths(run_dir);
  const std::vector<std::string> candidates =
      checkpoint.empty() ? std::vector<std::string>{paths.latest, paths.previous}
                         : std::vector<std::string>{checkpoint};
  std::string refusals;
  const auto good = rl::FirstGoodCheckpoint(candidates, &refusals);
  CHER_THROW_UNLESS(good.has_value(), "no usable checkpoint for ", run_dir, ":", refusals);
  rl::LearnerCore core(config.algo, config::TaskOf(config));
  ViewStream in(good->second.core());
  core.Load(in);
  return {core.PolicyWeights(), core.metrics().steps, good->first};
}

namespace {

CheckpointedPolicy FromPolicyFile(const rl::PolicyFile& file, const std::string& path) {
  return {file.acting, file.steps, path};
}

}  // namespace

config::RunConfig RunConfigOf(const std::string& source) {
  if (fs::is_regular_file(source)) {
    CHER_THROW_UNLESS(rl::IsPolicyFile(source), source,
                      " is neither a run directory nor a policy file (policy.ckpt)");
    return config::ParseRunConfig(rl::ReadPolicyFile(source).config_toml, source + " (its config)");
  }
  const fs::path config_path = fs::path(source) / "config.toml";
  CHER_THROW_UNLESS(fs::exists(config_path), source,
                    " is not a run directory (no config.toml) nor a policy file");
  return config::LoadRunConfig(config_path.string());
}

RunPolicy LoadRunPolicy(const std::string& source, const std::string& checkpoint) {
  if (fs::is_regular_file(source)) {
    CHER_THROW_UNLESS(checkpoint.empty(),
                      "a policy file stands alone: --checkpoint goes with a "
                      "run directory");
    CHER_THROW_UNLESS(rl::IsPolicyFile(source), source,
                      " is neither a run directory nor a policy file (policy.ckpt)");
    const rl::PolicyFile file = rl::ReadPolicyFile(source);
    return {config::ParseRunConfig(file.config_toml, source + " (its config)"),
            FromPolicyFile(file, source)};
  }
  const fs::path config_path = fs::path(source) / "config.toml";
  CHER_THROW_UNLESS(fs::exists(config_path), source,
                    " is not a run directory (no config.toml) nor a policy file");
  RunPolicy out{config::LoadRunConfig(config_path.string()), {}};
  const std::string kept = (fs::path(source) / rl::kPolicyFileName).string();
  const std::string file = !checkpoint.empty() ? checkpoint : "";
  if (!file.empty() && rl::IsPolicyFile(file)) {
    const rl::PolicyFile policy = rl::ReadPolicyFile(file);
    CHER_THROW_UNLESS(policy.run_id == out.config.run.run_id, file, " keeps the policy of run ",
                      policy.run_id, ", not of ", out.config.run.run_id);
    out.policy = FromPolicyFile(policy, file);
    return out;
  }
  const rl::CheckpointPaths paths(source);
  const bool any_checkpoint = fs::exists(paths.latest) || fs::exists(paths.previous);
  if (file.empty() && !any_checkpoint && fs::exists(kept)) {
    out.policy = FromPolicyFile(rl::ReadPolicyFile(kept), kept);
    return out;
  }
  out.policy = LoadPolicy(out.config, source, file);
  return out;
}

}  // namespace cher::actor
