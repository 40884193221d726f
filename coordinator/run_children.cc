#include "coordinator/run_children.h"

#include <filesystem>

#include "coordinator/train.h"

namespace cher::coordinator {

ChildSpec RunProcessSpec(const std::string& name, std::vector<std::string> argv,
                         const std::string& log_path, int max_restarts) {
  ChildSpec spec;
  spec.name = name;
  spec.argv = std::move(argv);
  spec.log_path = log_path;
  spec.max_restarts = max_restarts;
  spec.unblocks_stop_signals = true;
  return spec;
}

std::string TrainingActorName(int actor_id) { return "actor-" + std::to_string(actor_id); }

ChildSpec TrainingActorSpec(const std::string& actor_program, const std::string& config_path,
                            int actor_id, const std::string& log_path, int max_restarts) {
  return RunProcessSpec(
      TrainingActorName(actor_id),
      {actor_program, "--config", config_path, "--actor-id", std::to_string(actor_id)}, log_path,
      max_restarts);
}

std::string ProgramPath(const std::string& bin_dir, const std::string& name) {
  const std::filesystem::path bin = bin_dir.empty() ? ExecutableDirectory() : bin_dir;
  return (bin / name).string();
}

}  // namespace cher::coordinator
