#include "common/rl/schedule_tuner.h"

namespace cher::rl {

const char* UpdateScheduleName(UpdateSchedule schedule) {
  return schedule == UpdateSchedule::kSplit ? "split" : "owned";
}

void ScheduleTuner::Record(double seconds) {
  if (!probing_) {
    if (++kept_updates_ >= kKeepUpdates) {
      probing_ = true;
      kept_updates_ = 0;
      current_ = UpdateSchedule::kSplit;
    }
    return;
  }
  block_seconds_ += seconds;
  if (++block_updates_ == kBlockUpdates) EndBlock();
}

void ScheduleTuner::EndBlock() {
  // a block's best, not its mean: other processes taking a core slow some blocks, never speed
  // one up
  const int s = static_cast<int>(current_);
  if (blocks_done_ < 2 || block_seconds_ < best_block_[s]) best_block_[s] = block_seconds_;
  block_updates_ = 0;
  block_seconds_ = 0;
  ++blocks_done_;
  current_ = current_ == UpdateSchedule::kSplit ? UpdateSchedule::kOwned : UpdateSchedule::kSplit;
  if (blocks_done_ < 2 * kProbeBlocks) return;
  chosen_ = best_block_[1] < best_block_[0] ? UpdateSchedule::kOwned : UpdateSchedule::kSplit;
  current_ = chosen_;
  probing_ = false;
  blocks_done_ = 0;
  ++probes_;
}

}  // namespace cher::rl
