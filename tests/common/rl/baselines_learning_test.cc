// Learning on the analytic point task (support/point_task.h) through the in-process driver
// (common/rl/inprocess_driver.cc) for the paper's hierarchical baselines HIRO and HAC
// (common/rl/hiro.cc, common/rl/hac.cc), seeded and bounded in steps.
#include <gtest/gtest.h>

#include "tests/common/rl/test_chunks.h"

namespace cher::rl {
namespace {

TEST(BaselinesLearningTest, HiroLearns) {
  EXPECT_GE(testing::TrainOnPointTask(Algo::kHiro, 15000), 0.7);
}

TEST(BaselinesLearningTest, HacLearns) {
  EXPECT_GE(testing::TrainOnPointTask(Algo::kHac, 15000), 0.7);
}

}  // namespace
}  // namespace cher::rl
