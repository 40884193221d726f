#pragma once
/// @file
/// Which thread schedule a TD3 level's updates use, chosen by timing each. The schedules compute
/// the same bits (td3.h), so the choice moves only the wall time, never a result.

#include <cstdint>

namespace cher::rl {

/// How a TD3 level spreads an update over the nn threads.
enum class UpdateSchedule {
  /// Every large product split by rows across the threads, the twin critics side by side: best
  /// where the cores share their cache lines cheaply (one L3).
  kSplit,
  /// Every net whole on the thread that owns it (the actor step pipelined by pieces of the
  /// batch): best where a line moving between the cores costs much (separate L3s, some VMs).
  kOwned,
  /// Everything on the caller alone (nn::ScopedOneThread), the pool's threads asleep: kept where
  /// the threads do not make an update kMinThreadsGain faster (small networks), so the core
  /// they would take stays with the actors.
  kOneThread,
};
inline constexpr int kUpdateSchedules = 3;

const char* UpdateScheduleName(UpdateSchedule schedule);

/// Times blocks of updates under each schedule in turn (kProbeBlocks blocks of kBlockUpdates
/// each), then keeps the fastest for kKeepUpdates updates before probing again: a machine's cost
/// of moving lines between cores can change while a run goes (a VM's vCPUs moved), and so can
/// what the actors leave of the cores.
class ScheduleTuner {
 public:
  static constexpr int kBlockUpdates = 8;
  static constexpr int kProbeBlocks = 4;  // per schedule
  static constexpr int64_t kKeepUpdates = 4096;
  /// The threads are kept only where their best block is at least this much faster than one
  /// thread's: a second thread that saves less costs the actors more (a spinning core).
  static constexpr double kMinThreadsGain = 0.10;

  /// The schedule the next update should use.
  UpdateSchedule current() const { return current_; }

  /// Records that one update ran under current() in `seconds`, and moves on.
  void Record(double seconds);

  /// The schedule kept after the last probe (kSplit before the first has ended).
  UpdateSchedule chosen() const { return chosen_; }
  /// Completed probes so far.
  int64_t probes() const { return probes_; }
  /// The fastest block of `schedule` in the last completed probe, in seconds (0 before one).
  double best_block_seconds(UpdateSchedule schedule) const {
    return probes_ == 0 ? 0.0 : best_block_[static_cast<int>(schedule)];
  }

 private:
  void EndBlock();

  UpdateSchedule current_ = UpdateSchedule::kSplit;
  UpdateSchedule chosen_ = UpdateSchedule::kSplit;
  bool probing_ = true;
  int block_updates_ = 0;  // updates of the current block so far
  double block_seconds_ = 0;
  int blocks_done_ = 0;                       // blocks of this probe, every schedule
  double best_block_[kUpdateSchedules] = {};  // by schedule: the fastest block of this probe
  int64_t kept_updates_ = 0;
  int64_t probes_ = 0;
};

}  // namespace cher::rl
