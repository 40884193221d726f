// Learning on the analytic point task (common/rl/point_task.h) through the in-process driver
// (common/rl/inprocess_driver.cc): flat TD3, HRL and CHER, seeded and bounded in steps.
#include <gtest/gtest.h>

#include "tests/common/rl/test_chunks.h"

namespace cher::rl {
namespace {

TEST(LearningTest, FlatTd3ReachesTargets) {
  EXPECT_GE(testing::TrainOnPointTask(Algo::kTd3, 9000), 0.9);
}

TEST(LearningTest, HrlLearns) { EXPECT_GE(testing::TrainOnPointTask(Algo::kHrl, 15000), 0.7); }

TEST(LearningTest, CherLearns) { EXPECT_GE(testing::TrainOnPointTask(Algo::kCher, 15000), 0.7); }

}  // namespace
}  // namespace cher::rl
