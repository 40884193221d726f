#include "inspect/params.h"

#include "common/rl/checkpoint_file.h"
#include "common/util/checked_file.h"

namespace cher::inspect {

rl::ParamsHash HashCheckpoint(const std::string& path, const config::RunConfig& config) {
  const rl::CheckpointFile file = rl::CheckpointFile::Read(path);
  ViewStream in(file.core());
  rl::LearnerCore core(config.algo, config::TaskOf(config));
  core.Load(in);
  return rl::HashParams(core);
}

}  // namespace cher::inspect
