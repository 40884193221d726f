#pragma once
/// @file
/// Where a run's critics left what its rewards allow, from progress.csv: a run whose value
/// estimates leave their bound has diverged from that step on, and the report draws it apart
/// and leaves it out of every mean and comparison.

#include <optional>
#include <string>
#include <utility>

#include "common/config/run_config.h"
#include "common/util/csv.h"

namespace cher::coordinator {

/// The margin above 0 that a hierarchical worker's q_worker (the mean of Q_w¹ + r_w) may reach:
/// its intrinsic rewards are ≤ 0, so its true value is ≤ 0, and a critic that estimates more
/// than one unit of that reward above it has left the bound.
inline constexpr double kWorkerValueMargin = 1.0;

/// How far past r_max/(1 − γ) a flat or manager critic's mean value may go (a share of the
/// bound): the bound holds for every state, a batch's mean cannot pass it but by noise.
inline constexpr double kValueBoundMargin = 0.1;

/// The bounds a run's values must keep, from its config.
struct ValueBounds {
  bool worker_at_most_zero = false;  ///< hierarchical: q_worker ≤ kWorkerValueMargin
  /// |q_worker_critic| of flat TD3: reward_bound·reward_scale/(1 − γ), times 1 + the margin;
  /// 0 when the task's reward bound is unknown.
  double flat = 0.0;
  /// |q_manager| of a hierarchy but HAC (whose subgoal penalty is outside the rewards):
  /// meta_period·reward_bound·reward_scale/(1 − γ_m), times 1 + the margin; 0 when unknown.
  double manager = 0.0;
};

/// The bounds of `config`'s run.
ValueBounds BoundsOf(const config::RunConfig& config);

/// The first progress.csv row where the run diverged: a non-finite loss or value, or a value
/// beyond its bound. @returns (step, why).
std::optional<std::pair<double, std::string>> FindDivergence(const CsvTable& progress,
                                                             const ValueBounds& bounds);

}  // namespace cher::coordinator
