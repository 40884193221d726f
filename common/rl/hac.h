#pragma once
/// @file
/// HAC's manager transitions (paper appendix D): hindsight action transitions, whose goal is the
/// one the period achieved, and a penalty transition for every subgoal test the worker missed.
/// The worker's hindsight goals are HierarchicalReplay::SampleWorkerHindsight.

#include "common/rl/goals.h"
#include "common/rl/replay.h"

namespace cher::rl {

/// The goal a period achieved, h-consistent with its start: s_end − s_0 over the goal indices
/// (relative) or s_end (absolute). `goal` receives goals.dim() values.
void AchievedGoal(const GoalSpace& goals, const float* start_obs, const float* end_obs,
                  float* goal);

/// Whether the goal g0 set at `start_obs` was missed at `end_obs`: the goal carried there by h
/// (relative s_0 + g0 − s_end; absolute g0 − s_end) is longer than `threshold`.
bool GoalMissed(const GoalSpace& goals, const float* start_obs, const float* goal0,
                const float* end_obs, double threshold);

/// The manager critic's batch from a sampled one: column j of `in` gives a hindsight action
/// transition (goal = AchievedGoal, reward and bootstrap as stored), and, when its period was a
/// subgoal test whose goal was missed, one more column: the original goal, reward −k (k the
/// meta-period) and no bootstrap. Writes state, goal, reward, next_state and not_done of `out`.
/// @returns the number of penalty transitions.
int BuildHacManagerBatch(const ManagerBatch& in, const GoalSpace& goals, int meta_period,
                         double threshold, ManagerBatch* out);

}  // namespace cher::rl
