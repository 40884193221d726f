#pragma once
/// @file
/// How a run's cher processes are supervised, wherever they run: `train` starts a learner and
/// its actors on one host, `actors` starts more training actors of a live run on another
/// (docs/CLUSTER.md). Both give every process the same restart policy, so an actor is restarted
/// on a remote host exactly as it would be beside its learner.

#include <string>
#include <vector>

#include "common/util/supervisor.h"

namespace cher::coordinator {

/// Restarts a run's process gets after abnormal exits unless `--max-restarts` says otherwise.
inline constexpr int kDefaultMaxRestarts = 5;

/// A cher program of a run under supervision: its standard output and error appended to
/// `log_path`, restarted up to `max_restarts` times after abnormal exits (exit 2, bad arguments
/// or config, is final), its stop signals blocked from fork until its own handlers take them.
ChildSpec RunProcessSpec(const std::string& name, std::vector<std::string> argv,
                         const std::string& log_path, int max_restarts);

/// The name a training actor is supervised under: "actor-<id>".
std::string TrainingActorName(int actor_id);

/// Training actor `actor_id` of the run whose resolved config is `config_path`, started from
/// `actor_program` (cher-actor) and supervised as RunProcessSpec says.
ChildSpec TrainingActorSpec(const std::string& actor_program, const std::string& config_path,
                            int actor_id, const std::string& log_path, int max_restarts);

/// The cher program `name` (cher-learner, cher-actor) in `bin_dir`, or beside this executable
/// when `bin_dir` is empty.
std::string ProgramPath(const std::string& bin_dir, const std::string& name);

}  // namespace cher::coordinator
