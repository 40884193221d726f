// Tests dynamic λ (common/rl/learner_core.cc, AdaptLambda and its schedule).
#include <cmath>

#include <gtest/gtest.h>

#include "common/rl/learner_core.h"
#include "support/point_task.h"
#include "tests/common/rl/test_chunks.h"

namespace cher::rl {
using support::PointTask;
namespace {

LearnerCore DynamicCore(double delta) {
  RlConfig config = testing::SmallConfig(Algo::kCher);
  config.delta = delta;
  PointTask env;
  return LearnerCore(config, TaskFromSpec(env.spec(), config.algo));
}

TEST(LambdaTest, StartsAtExpOfInitialLog) {
  LearnerCore dut = DynamicCore(-5.0);
  EXPECT_NEAR(dut.lambda(), std::exp(-4.2), 1e-6);
}

TEST(LambdaTest, RisesWhileWorkerValueIsBelowDelta) {
  LearnerCore dut = DynamicCore(-5.0);
  double previous = dut.lambda();
  for (int i = 0; i < 500; ++i) {
    dut.AdaptLambda(-8.0);  // the worker's value sits below δ
    ASSERT_GT(dut.lambda(), previous);
    previous = dut.lambda();
  }
}

TEST(LambdaTest, FallsWhileWorkerValueIsAboveDeltaAndStaysPositive) {
  LearnerCore dut = DynamicCore(-5.0);
  double previous = dut.lambda();
  for (int i = 0; i < 50000; ++i) {
    dut.AdaptLambda(-1.0);
    ASSERT_LT(dut.lambda(), previous);
    ASSERT_GT(dut.lambda(), 0.0);
    previous = dut.lambda();
  }
  EXPECT_LT(dut.lambda(), std::exp(-4.2) * 0.01);
}

TEST(LambdaTest, FixedLambdaAndHrlDoNotAdapt) {
  RlConfig config = testing::SmallConfig(Algo::kCher);
  config.lambda = 0.005;
  PointTask env;
  LearnerCore fixed(config, TaskFromSpec(env.spec(), config.algo));
  fixed.AdaptLambda(-100.0);
  EXPECT_EQ(fixed.lambda(), 0.005);
  config.algo = Algo::kHrl;
  config.delta = -1.0;
  LearnerCore hrl(config, TaskFromSpec(env.spec(), config.algo));
  hrl.AdaptLambda(-100.0);
  EXPECT_EQ(hrl.lambda(), 0.0);
}

TEST(LambdaTest, AdaptsOnlyAfterStartUpdatesWithRealCritic) {
  // the schedule: λ holds still for lambda_start_updates manager updates, then moves with a
  // critic whose value sits below a high δ (the worker cannot reach δ = +10: rewards are ≤ 0)
  RlConfig config = testing::SmallConfig(Algo::kCher);
  config.delta = 10.0;
  config.lambda_start_updates = 5;
  PointTask env;
  LearnerCore dut(config, TaskFromSpec(env.spec(), config.algo));
  for (const auto& chunk : testing::PointChunks(8, 25, 0, 1, true, 3)) dut.Ingest(chunk);
  const double initial = dut.lambda();
  for (int i = 0; i < 50; ++i) dut.UpdateOnce();  // 5 manager critic updates
  EXPECT_EQ(dut.metrics().updates_manager, 5);
  EXPECT_EQ(dut.lambda(), initial);
  for (int i = 0; i < 100; ++i) dut.UpdateOnce();
  EXPECT_GT(dut.lambda(), initial);
  EXPECT_LT(dut.metrics().q_worker, 10.0);
}

}  // namespace
}  // namespace cher::rl
