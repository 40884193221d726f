// Tests coordinator/divergence.cc: the bounds a run's values keep, from its config, and the first
// progress row past one.
#include "coordinator/divergence.h"

#include <gtest/gtest.h>

namespace cher::coordinator {
namespace {

config::RunConfig Config(rl::Algo algo, double reward_bound, double scale) {
  config::RunConfig c;
  c.algo.algo = algo;
  c.task.reward_bound = reward_bound;
  c.task.reward_scale = scale;
  c.algo.meta_period = 10;
  c.algo.worker.gamma = 0.99;
  c.algo.manager.gamma = 0.99;
  return c;
}

TEST(DivergenceTest, TheBoundsAreWhatTheRewardsAllow) {
  // Ant Maze: |r| <= 56.6 a step, scale 0.1; a flat critic's values are within r/(1 − γ) = 566,
  // a manager's (10 steps a period) within 5 657, each with 10 % to spare
  const ValueBounds flat = BoundsOf(Config(rl::Algo::kTd3, 56.5685, 0.1));
  EXPECT_FALSE(flat.worker_at_most_zero);
  EXPECT_NEAR(flat.flat, 1.1 * 565.685, 1e-2);
  EXPECT_EQ(flat.manager, 0.0);
  const ValueBounds cher = BoundsOf(Config(rl::Algo::kCher, 56.5685, 0.1));
  EXPECT_TRUE(cher.worker_at_most_zero);
  EXPECT_NEAR(cher.manager, 1.1 * 5656.85, 1e-1);
  // HAC's manager earns a subgoal penalty besides the rewards: no bound; an unknown task: none
  EXPECT_EQ(BoundsOf(Config(rl::Algo::kHac, 56.5685, 0.1)).manager, 0.0);
  EXPECT_EQ(BoundsOf(Config(rl::Algo::kCher, 0.0, 0.1)).manager, 0.0);
}

TEST(DivergenceTest, TheFirstRowPastABoundIsWhereTheRunDiverged) {
  const CsvTable progress = CsvTable::Parse(
      "steps,q_worker,critic_loss_worker,q_worker_critic,q_manager\n"
      "1000,-40,0.5,-50,-300\n2000,0.9,0.4,-60,-6000\n3000,-2,0.3,-60,-7000\n"
      "4000,35.5,0.2,-60,-7000\n");
  ValueBounds bounds;
  bounds.worker_at_most_zero = true;
  bounds.manager = 6222.5;
  const auto dut = FindDivergence(progress, bounds);
  ASSERT_TRUE(dut.has_value());
  EXPECT_EQ(dut->first, 3000);  // the manager's -7000, before the worker's 35.5 at 4000
  EXPECT_NE(dut->second.find("q_manager is -7000.0 at step 3000"), std::string::npos)
      << dut->second;
  bounds.manager = 0;  // unknown: only the worker's bound
  const auto worker = FindDivergence(progress, bounds);
  ASSERT_TRUE(worker.has_value());
  EXPECT_EQ(worker->first, 4000);
  EXPECT_NE(worker->second.find("q_worker is 35.5 at step 4000"), std::string::npos)
      << worker->second;
  // flat TD3: its own critic's |value| against r/(1 − γ)
  ValueBounds flat;
  flat.flat = 55.0;
  const auto td3 = FindDivergence(progress, flat);
  ASSERT_TRUE(td3.has_value());
  EXPECT_EQ(td3->first, 2000);
  // a non-finite loss diverges any run; a table of older runs without the new columns keeps
  // only the bounds it can show
  const auto nan = FindDivergence(
      CsvTable::Parse("steps,q_worker,critic_loss_worker\n1000,0,0.5\n2000,0,nan\n"), flat);
  ASSERT_TRUE(nan.has_value());
  EXPECT_EQ(nan->first, 2000);
  EXPECT_FALSE(
      FindDivergence(CsvTable::Parse("steps,q_worker\n1000,-1\n2000,-3\n"), bounds).has_value());
}

}  // namespace
}  // namespace cher::coordinator
