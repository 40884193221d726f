#pragma once
/// @file
/// The report's figures from runs' trajectories/ (written by `cher-actor --trace`): on the MuJoCo
/// tasks the agent's path and the manager's goals over the layout, one panel per run side by side
/// (the paper's goal-trajectory figure, HRL beside CHER); on Ring Road and the Highway the
/// space-time diagram of all-human driving on the first run's episode, then each run's policy on
/// it (waves dissipated or not), each panel titled with its mean speed.

#include <filesystem>
#include <string>
#include <vector>

namespace cher::coordinator {

/// One panel: a run directory that holds trajectories/trace.json, and its title.
struct TracedRun {
  std::string label;
  std::string dir;
};

/// Whether `run_dir` holds a trace (trajectories/trace.json).
bool HasTrace(const std::string& run_dir);

/// Draws one figure of `runs` (all of one environment) into `png`. @throws cher::Error when a
/// trace file is missing or unreadable, or gnuplot fails.
void DrawTrajectoryFigure(const std::vector<TracedRun>& runs, const std::filesystem::path& png);

}  // namespace cher::coordinator
