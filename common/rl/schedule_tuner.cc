#include "common/rl/schedule_tuner.h"

namespace cher::rl {

const char* UpdateScheduleName(UpdateSchedule schedule) {
  switch (schedule) {
    case UpdateSchedule::kSplit:
      return "split";
    case UpdateSchedule::kOwned:
      return "owned";
    case UpdateSchedule::kOneThread:
      return "one-thread";
  }
  return "?";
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
  if (blocks_done_ < kUpdateSchedules || block_seconds_ < best_block_[s]) {
    best_block_[s] = block_seconds_;
  }
  block_updates_ = 0;
  block_seconds_ = 0;
  ++blocks_done_;
  current_ = static_cast<UpdateSchedule>((s + 1) % kUpdateSchedules);
  if (blocks_done_ < kUpdateSchedules * kProbeBlocks) return;
  const auto best = [this](UpdateSchedule schedule) {
    return best_block_[static_cast<int>(schedule)];
  };
  const UpdateSchedule threaded = best(UpdateSchedule::kOwned) < best(UpdateSchedule::kSplit)
                                      ? UpdateSchedule::kOwned
                                      : UpdateSchedule::kSplit;
  const bool threads_pay =
      best(threaded) <= (1.0 - kMinThreadsGain) * best(UpdateSchedule::kOneThread);
  chosen_ = threads_pay ? threaded : UpdateSchedule::kOneThread;
  current_ = chosen_;
  probing_ = false;
  blocks_done_ = 0;
  ++probes_;
}

}  // namespace cher::rl
