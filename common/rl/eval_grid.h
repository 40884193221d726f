#pragma once
/// @file
/// A run's evaluation grid: the steps at which it is evaluated (every `every_steps`, and the final
/// step), and which block of the evaluation stream each one draws its episodes from. The learner
/// decides from it when an evaluation is due, the eval actor which episodes to play, so a
/// restarted eval actor or a resumed run evaluates at the same steps on the same episodes.

#include <algorithm>
#include <cstdint>

namespace cher::rl {

/// The grid of a run of `total_steps` evaluated every `every_steps`: k·every_steps for every
/// k ≥ 1 with k·every_steps < total_steps, then total_steps itself (the final evaluation).
struct EvalGrid {
  int64_t every_steps = 1;
  int64_t total_steps = 1;

  /// The first grid step after `steps` (total_steps when none is before it). @pre steps < total.
  int64_t NextAfter(int64_t steps) const {
    return std::min((std::max<int64_t>(steps, 0) / every_steps + 1) * every_steps, total_steps);
  }

  /// Whether `step` is on the grid.
  bool Contains(int64_t step) const {
    return step == total_steps || (step > 0 && step < total_steps && step % every_steps == 0);
  }

  /// The block of the evaluation stream that the evaluation at grid step `step` plays: k − 1 for
  /// k·every_steps, and the next block for a final step between two grid steps.
  int64_t Block(int64_t step) const { return (step + every_steps - 1) / every_steps - 1; }
};

}  // namespace cher::rl
