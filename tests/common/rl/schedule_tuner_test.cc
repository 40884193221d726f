// Tests common/rl/schedule_tuner.cc: the tuner keeps the schedule whose blocks ran fastest, keeps
// one thread where the threads gain too little, and probes all again after kKeepUpdates.
#include "common/rl/schedule_tuner.h"

#include <gtest/gtest.h>

#include <array>

namespace cher::rl {
namespace {

// seconds an update takes under each schedule, by UpdateSchedule's value
using Times = std::array<double, kUpdateSchedules>;

// Runs `updates` updates of which each takes times[schedule] by the schedule it ran under;
// returns how many ran under each.
std::array<int64_t, kUpdateSchedules> RunUpdates(ScheduleTuner& tuner, int64_t updates,
                                                 const Times& times) {
  std::array<int64_t, kUpdateSchedules> ran{};
  for (int64_t u = 0; u < updates; ++u) {
    const int s = static_cast<int>(tuner.current());
    ran[s] += 1;
    tuner.Record(times[s]);
  }
  return ran;
}

constexpr int64_t kProbe =
    kUpdateSchedules * ScheduleTuner::kProbeBlocks * ScheduleTuner::kBlockUpdates;
constexpr double kBlock = ScheduleTuner::kBlockUpdates;

// the schedule a fresh tuner keeps after one probe under `times`
UpdateSchedule ChosenAfterOneProbe(const Times& times) {
  ScheduleTuner tuner;
  RunUpdates(tuner, kProbe, times);
  EXPECT_EQ(tuner.probes(), 1);
  return tuner.chosen();
}

TEST(ScheduleTunerTest, KeepsTheFastestScheduleAfterTimingEachInTurn) {
  ScheduleTuner tuner;
  EXPECT_EQ(tuner.current(), UpdateSchedule::kSplit);
  EXPECT_EQ(tuner.best_block_seconds(UpdateSchedule::kSplit), 0.0);  // no probe yet
  // the probe: each in turn, a block each (split, owned, one thread)
  const auto probe = RunUpdates(tuner, kProbe, {2e-3, 1e-3, 3e-3});
  for (const int64_t ran : probe) EXPECT_EQ(ran, kProbe / kUpdateSchedules);
  EXPECT_EQ(tuner.probes(), 1);
  EXPECT_EQ(tuner.chosen(), UpdateSchedule::kOwned);
  EXPECT_NEAR(tuner.best_block_seconds(UpdateSchedule::kSplit), kBlock * 2e-3, 1e-12);
  EXPECT_NEAR(tuner.best_block_seconds(UpdateSchedule::kOwned), kBlock * 1e-3, 1e-12);
  EXPECT_NEAR(tuner.best_block_seconds(UpdateSchedule::kOneThread), kBlock * 3e-3, 1e-12);
  // kept until the next probe
  const auto kept = RunUpdates(tuner, ScheduleTuner::kKeepUpdates, {2e-3, 1e-3, 3e-3});
  EXPECT_EQ(kept[static_cast<int>(UpdateSchedule::kOwned)], ScheduleTuner::kKeepUpdates);
  // the machine changed: the next probe finds split fastest and keeps it
  RunUpdates(tuner, kProbe, {1e-3, 3e-3, 3e-3});
  EXPECT_EQ(tuner.probes(), 2);
  EXPECT_EQ(tuner.chosen(), UpdateSchedule::kSplit);
  EXPECT_EQ(tuner.current(), UpdateSchedule::kSplit);
  // the second probe's blocks, not the first's
  EXPECT_NEAR(tuner.best_block_seconds(UpdateSchedule::kOwned), kBlock * 3e-3, 1e-12);
}

TEST(ScheduleTunerTest, KeepsOneThreadWhereTheThreadsGainTooLittle) {
  // 7 % faster on two threads: not worth the core the actors lose
  EXPECT_EQ(ChosenAfterOneProbe({0.95e-3, 0.93e-3, 1e-3}), UpdateSchedule::kOneThread);
  // slower on two threads (small networks, a busy second core)
  EXPECT_EQ(ChosenAfterOneProbe({1.2e-3, 1.1e-3, 1e-3}), UpdateSchedule::kOneThread);
  // 11 % faster: the threads pay
  EXPECT_EQ(ChosenAfterOneProbe({0.95e-3, 0.89e-3, 1e-3}), UpdateSchedule::kOwned);
  EXPECT_EQ(ChosenAfterOneProbe({0.6e-3, 0.7e-3, 1e-3}), UpdateSchedule::kSplit);
  // one thread kept, then a later probe finds the threads paying again
  ScheduleTuner tuner;
  RunUpdates(tuner, kProbe + ScheduleTuner::kKeepUpdates, {1.2e-3, 1.1e-3, 1e-3});
  EXPECT_EQ(tuner.current(), UpdateSchedule::kSplit);  // probing again, from split
  RunUpdates(tuner, kProbe, {0.6e-3, 0.7e-3, 1e-3});
  EXPECT_EQ(tuner.chosen(), UpdateSchedule::kSplit);
}

TEST(ScheduleTunerTest, ASlowedBlockDoesNotDecide) {
  // another process takes the core during one of owned's blocks: its best block still wins
  ScheduleTuner tuner;
  int64_t u = 0;
  while (tuner.probes() == 0) {
    const UpdateSchedule s = tuner.current();
    const bool disturbed = u >= 8 && u < 16;  // owned's first block
    tuner.Record(s == UpdateSchedule::kSplit       ? 2e-3
                 : s == UpdateSchedule::kOneThread ? 3e-3
                 : disturbed                       ? 50e-3
                                                   : 1.5e-3);
    ++u;
  }
  EXPECT_EQ(tuner.chosen(), UpdateSchedule::kOwned);
  EXPECT_NEAR(tuner.best_block_seconds(UpdateSchedule::kOwned),
              ScheduleTuner::kBlockUpdates * 1.5e-3, 1e-12);
  EXPECT_STREQ(UpdateScheduleName(UpdateSchedule::kOwned), "owned");
  EXPECT_STREQ(UpdateScheduleName(UpdateSchedule::kSplit), "split");
  EXPECT_STREQ(UpdateScheduleName(UpdateSchedule::kOneThread), "one-thread");
}

}  // namespace
}  // namespace cher::rl
