#pragma once
/// @file
/// `cher-coordinator actors`: more training actors for a live run, on the host this runs on
/// (docs/CLUSTER.md). Before it starts anything it listens on the run's bus: the run must be
/// live (its learner heard), the ids free (no live actor of the run holds one), and a ttl=0 URL
/// used only on the learner's own host. Then it supervises the actors as `train` does
/// (run_children.h) until the learner stops the run, the learner is gone, the actors fail past
/// their restarts, or a signal asks it to stop.

#include <iosfwd>
#include <string>
#include <vector>

#include "coordinator/run_children.h"

namespace cher::coordinator {

/// How `actors` runs.
struct ActorHostOptions {
  std::string config_path;  ///< the run's resolved config.toml (a copy of it on this host)
  std::vector<int> ids;     ///< training actor ids to run here (ParseActorIds)
  /// Where actor-<id>.log go; empty: `<config dir>/actors-<host>`.
  std::string logs_dir;
  int max_restarts = kDefaultMaxRestarts;  ///< restarts per actor after abnormal exits
  double listen_s = 3.0;       ///< how long to listen for the learner and for colliding actors
  double status_s = 30.0;      ///< cadence of the status line on stderr
  double actor_exit_s = 30.0;  ///< after the learner's stop, how long actors may take to stop
  double stop_grace_s = 10.0;  ///< SIGTERM → SIGKILL grace when stopping actors
  std::string bin_dir;         ///< where cher-actor is; empty: beside this executable
};

/// The actor ids of `text`: a range "A-B" (both included) or a comma list "1,3,4", each in
/// [0, 63] (cher-actor's --actor-id), none twice. @throws cher::Error saying what is wrong.
std::vector<int> ParseActorIds(const std::string& text);

/// The folder actor logs go to by default: `actors-<host>` beside the config file.
std::string DefaultActorLogsDir(const std::string& config_path);

/// Runs `actors`, printing events and status lines to `err`. Never throws.
/// @returns 0 when every actor ended because the learner stopped the run; kExitFailure (1) when
/// actors failed past their restarts, the learner fell silent for actor.learner_timeout_s, or a
/// signal stopped them; kExitUsage (2), having started nothing and made no folder, for bad
/// arguments, a config that cannot be read, a run that is not live, ids that live actors of the
/// run hold, or a ttl=0 URL on a host other than the learner's.
int RunActorHost(const ActorHostOptions& options, std::ostream& err);

}  // namespace cher::coordinator
