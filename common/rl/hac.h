#pragma once
/// @file
/// HAC's manager transitions (paper appendix D): hindsight action transitions, whose goal is the
/// one the period achieved, and a penalty transition for every subgoal test the worker missed.
/// The worker's hindsight goals are HierarchicalReplay::SampleWorkerHindsight.
///
/// The penalty. HAC's is −H with no bootstrap: with its rewards of −1 per action that is the
/// lowest value a level's critic can hold, so a missed subgoal is never worth proposing. The
/// manager here is rewarded with the period's environment reward sum r (DESIGN.md §6), which is
/// not −1: on point-maze r ≈ −35 and the bootstrapped values are far below −k, so a penalty of −k
/// made every missed goal the best action there was. The penalty keeps HAC's meaning in the
/// manager's own units: min(r, 0) / (1 − γ), the value of paying this period's cost forever (the
/// critic bootstraps through time limits, so 1 / (1 − γ) is its horizon), with no bootstrap.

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
/// subgoal test whose goal was missed, one more column: the original goal, reward
/// HacPenalty(r, gamma) (r the period's stored reward) and no bootstrap. Writes state, goal,
/// reward, next_state and not_done of `out`.
/// @returns the number of penalty transitions.
int BuildHacManagerBatch(const ManagerBatch& in, const GoalSpace& goals, double gamma,
                         double threshold, ManagerBatch* out);

/// The penalty of a missed subgoal test whose period earned `period_reward` (scaled sum):
/// min(period_reward, 0) / (1 − gamma). A period that earned 0 or more gives 0, earning nothing
/// forever, the lowest value only where rewards are never negative. @pre 0 ≤ gamma < 1.
float HacPenalty(float period_reward, double gamma);

}  // namespace cher::rl
