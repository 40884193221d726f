#include "actor/checkpointed_policy.h"

#include <filesystem>
#include <optional>
#include <vector>

#include "common/rl/checkpoint_file.h"
#include "common/rl/learner_core.h"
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
  for (const std::string& path : candidates) {
    if (!fs::exists(path)) {
      refusals += "\n  " + path + ": no such file";
      continue;
    }
    std::optional<rl::CheckpointFile> file;
    try {
      file = rl::CheckpointFile::Read(path);
    } catch (const Error& e) {
      refusals += std::string("\n  ") + e.what();
      continue;
    }
    rl::LearnerCore core(config.algo, config::TaskOf(config));
    ViewStream in(file->core());
    core.Load(in);
    return {core.PolicyWeights(), core.metrics().steps, path};
  }
  CHER_THROW_UNLESS(false, "no usable checkpoint for ", run_dir, ":", refusals);
  return {};
}

}  // namespace cher::actor
