// Learning on the analytic point task (support/point_task.h) through the in-process driver
// (common/rl/inprocess_driver.cc): flat TD3, HRL and CHER, seeded and bounded in steps.
#include <gtest/gtest.h>

#include "tests/common/rl/test_chunks.h"

namespace cher::rl {
namespace {

TEST(LearningTest, FlatTd3ReachesTargets) {
  EXPECT_GE(testing::TrainOnPointTask(Algo::kTd3, 9000), 0.9);
}

// 20 000 steps since the worker samples as h-baselines does (never a period's last step): at 15 000
// seed 5 reached 2 of 3 targets (return −6.9) where the all-steps sampler reached 3 (−6.1); over
// seeds 1–8 the two samplers' returns at 15 000 agree within their spread (−9.0 and −8.7 mean).
TEST(LearningTest, HrlLearns) { EXPECT_GE(testing::TrainOnPointTask(Algo::kHrl, 20000), 0.7); }

TEST(LearningTest, CherLearns) { EXPECT_GE(testing::TrainOnPointTask(Algo::kCher, 15000), 0.7); }

}  // namespace
}  // namespace cher::rl
