// Tests LearnerCore's update schedule (common/rl/learner_core.cc): every period counts worker
// updates, so at updates_per_step = 2 the manager and the worker's actor update twice as often
// per environment step, the rate of h-baselines' nb_train_steps = 2.
#include <gtest/gtest.h>

#include "common/rl/learner_core.h"
#include "support/point_task.h"
#include "tests/common/rl/test_chunks.h"

namespace cher::rl {
namespace {

// the core's counters after `steps` environment steps of the point task at `updates_per_step`
LearnerMetrics After(int64_t steps, double updates_per_step) {
  RlConfig config = testing::SmallConfig(Algo::kCher);
  config.updates_per_step = updates_per_step;
  LearnerCore core(config, TaskFromSpec(support::PointTask().spec(), Algo::kCher));
  for (const auto& chunk : testing::PointChunks(static_cast<int>(steps / 50), 50, 0, 1, true, 3)) {
    core.Ingest(chunk);
    core.RunDueUpdates();
  }
  return core.metrics();
}

TEST(UpdateScheduleTest, EveryPeriodCountsWorkerUpdatesAtAnyUpdateToDataRatio) {
  // learning starts once 64 transitions are held: the first chunk's 50 steps, then the second
  const LearnerMetrics one = After(1000, 1.0);
  const LearnerMetrics two = After(1000, 2.0);
  ASSERT_EQ(one.steps, 1000);
  const int64_t learning = 1000 - 100;  // steps since learning began (at the second chunk)
  EXPECT_EQ(one.updates_worker, learning);
  EXPECT_EQ(two.updates_worker, 2 * learning);
  // the manager's critic every manager_critic_every = 10 worker updates: every 10 environment
  // steps at a ratio of 1, every 5 at 2
  EXPECT_EQ(one.updates_manager, learning / 10);
  EXPECT_EQ(two.updates_manager, 2 * learning / 10);
}

}  // namespace
}  // namespace cher::rl
