// Tests common/rl/schedule_tuner.cc: the tuner keeps the schedule whose blocks ran faster, and
// probes both again after kKeepUpdates.
#include "common/rl/schedule_tuner.h"

#include <gtest/gtest.h>

namespace cher::rl {
namespace {

// Runs `updates` updates of which each takes split_s or owned_s by the schedule it ran under;
// returns how many ran under each.
std::pair<int64_t, int64_t> RunUpdates(ScheduleTuner& tuner, int64_t updates, double split_s,
                                       double owned_s) {
  int64_t split = 0, owned = 0;
  for (int64_t u = 0; u < updates; ++u) {
    const bool is_split = tuner.current() == UpdateSchedule::kSplit;
    (is_split ? split : owned) += 1;
    tuner.Record(is_split ? split_s : owned_s);
  }
  return {split, owned};
}

TEST(ScheduleTunerTest, KeepsTheFasterScheduleAfterTimingBothInTurn) {
  constexpr int64_t kProbe = 2 * ScheduleTuner::kProbeBlocks * ScheduleTuner::kBlockUpdates;
  ScheduleTuner tuner;
  EXPECT_EQ(tuner.current(), UpdateSchedule::kSplit);
  EXPECT_EQ(tuner.best_block_seconds(UpdateSchedule::kSplit), 0.0);  // no probe yet
  // the probe: both in turn, a block each
  const auto probe = RunUpdates(tuner, kProbe, 2e-3, 1e-3);
  EXPECT_EQ(probe.first, kProbe / 2);
  EXPECT_EQ(probe.second, kProbe / 2);
  EXPECT_EQ(tuner.probes(), 1);
  EXPECT_EQ(tuner.chosen(), UpdateSchedule::kOwned);
  constexpr double kBlock = ScheduleTuner::kBlockUpdates;
  EXPECT_NEAR(tuner.best_block_seconds(UpdateSchedule::kSplit), kBlock * 2e-3, 1e-12);
  EXPECT_NEAR(tuner.best_block_seconds(UpdateSchedule::kOwned), kBlock * 1e-3, 1e-12);
  // kept until the next probe
  const auto kept = RunUpdates(tuner, ScheduleTuner::kKeepUpdates, 2e-3, 1e-3);
  EXPECT_EQ(kept.first, 0);
  EXPECT_EQ(kept.second, ScheduleTuner::kKeepUpdates);
  // the machine changed: the next probe finds split faster and keeps it
  RunUpdates(tuner, kProbe, 1e-3, 3e-3);
  EXPECT_EQ(tuner.probes(), 2);
  EXPECT_EQ(tuner.chosen(), UpdateSchedule::kSplit);
  EXPECT_EQ(tuner.current(), UpdateSchedule::kSplit);
  // the second probe's blocks, not the first's
  EXPECT_NEAR(tuner.best_block_seconds(UpdateSchedule::kOwned), kBlock * 3e-3, 1e-12);
}

TEST(ScheduleTunerTest, ASlowedBlockDoesNotDecide) {
  // another process takes the core during one of owned's blocks: its best block still wins
  ScheduleTuner tuner;
  int64_t u = 0;
  while (tuner.probes() == 0) {
    const bool is_split = tuner.current() == UpdateSchedule::kSplit;
    const bool disturbed = u >= 8 && u < 16;  // owned's first block
    tuner.Record(is_split ? 2e-3 : (disturbed ? 50e-3 : 1.5e-3));
    ++u;
  }
  EXPECT_EQ(tuner.chosen(), UpdateSchedule::kOwned);
  EXPECT_NEAR(tuner.best_block_seconds(UpdateSchedule::kOwned),
              ScheduleTuner::kBlockUpdates * 1.5e-3, 1e-12);
  EXPECT_STREQ(UpdateScheduleName(UpdateSchedule::kOwned), "owned");
  EXPECT_STREQ(UpdateScheduleName(UpdateSchedule::kSplit), "split");
}

}  // namespace
}  // namespace cher::rl
