#pragma once
/// @file
/// `cher-actor --trace RUN_DIR`: one deterministic evaluation episode of a run's checkpointed
/// policy per evaluation target, written into RUN_DIR/trajectories/ (DESIGN.md §5) for the
/// report's figures. MuJoCo tasks: the agent's path and the manager's goals in the plane, and the
/// layout they move in; the traffic tasks (Ring Road, Highway): every vehicle's space-time
/// samples, beside the all-human road on the same episode. The episodes are the run's first
/// evaluation episodes (the evaluation stream of its seed), so every trace of one seed starts from
/// the same states.

#include <string>

namespace cher::actor {

struct TraceOptions {
  std::string run_dir;
  /// Where the files go; "" is RUN_DIR/trajectories.
  std::string out_dir;
  /// The checkpoint whose policy acts; "" is the newest good one (latest, else previous).
  std::string checkpoint;
  /// Space-time samples every this many steps (the traffic tasks; on the highway a step is an
  /// action of 1.2 s).
  int space_time_every = 5;
};

/// Writes the traces and prints one line per file. @throws cher::Error when the run has no
/// usable checkpoint, the task cannot be traced, or a file cannot be written.
void WriteTraces(const TraceOptions& options);

}  // namespace cher::actor
