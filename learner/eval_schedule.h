#pragma once
/// @file
/// The learner's side of the run's evaluation grid (common/rl/eval_grid.h): the policy as it was
/// when the run first reached each grid step, kept until that step's evaluation is recorded and
/// handed to the eval actor oldest first. A restarted eval actor is handed the same step again,
/// and the pending policies travel in checkpoints, so neither a restart nor a resume moves an
/// evaluation off the grid or evaluates one step twice.

#include <cstdint>
#include <map>
#include <set>

#include "common/messages/messages.h"
#include "common/rl/eval_grid.h"
#include "common/util/binary_io.h"

namespace cher::learner {

/// Which evaluations a run owes, and the policies they evaluate.
class EvalSchedule {
 public:
  /// A schedule on `grid` that has passed no step yet.
  explicit EvalSchedule(rl::EvalGrid grid);

  /// Whether the run, at `steps`, has reached a grid step it has not taken a policy for.
  bool Due(int64_t steps) const { return !final_taken_ && steps >= next_step_; }

  /// Keeps `weights` as the policy of the next grid step (its learner_steps set to that step)
  /// and moves on. @returns the grid step. @pre Due(...) was true.
  int64_t Take(WeightsVersion weights);

  /// The policy of the oldest grid step not yet recorded, or nullptr when none is owed.
  const WeightsVersion* Oldest() const;

  /// Forgets the pending policy of `step`, whose evaluation is now recorded.
  void Recorded(int64_t step) { pending_.erase(step); }

  /// Forgets the pending policies of every step in `recorded` (a resumed run's eval.csv rows).
  void DropRecorded(const std::set<int64_t>& recorded);

  /// Whether the final step has been taken and every evaluation recorded.
  bool Complete() const { return final_taken_ && pending_.empty(); }

  /// Starts over at the grid step after `steps` with nothing owed: a run resumed from a
  /// checkpoint written before schedules were saved.
  void StartAfter(int64_t steps);

  const rl::EvalGrid& grid() const { return grid_; }
  int64_t next_step() const { return next_step_; }
  size_t pending() const { return pending_.size(); }

  /// The schedule in a checkpoint: the next step and every pending policy.
  void Save(BinaryWriter& out) const;
  /// @throws cher::Error for a schedule of another grid or an implausible one.
  void Load(BinaryReader& in);

 private:
  rl::EvalGrid grid_;
  int64_t next_step_ = 0;
  bool final_taken_ = false;
  std::map<int64_t, WeightsVersion> pending_;  // by grid step
};

}  // namespace cher::learner
