// Tests common/rl/goals.cc.
#include "common/rl/goals.h"

#include <cmath>

#include <gtest/gtest.h>

#include "common/util/check.h"

namespace cher::rl {
namespace {

TEST(GoalSpaceTest, RelativeTransitionAndReward) {
  const GoalSpace dut({0, 2}, {-1, -1}, {1, 1}, envs::GoalMode::kRelative);
  const float s[] = {1.0f, 9.0f, 2.0f};
  const float g[] = {0.5f, -0.25f};
  const float s_next[] = {1.25f, 7.0f, 1.5f};
  float g_next[2];
  dut.Transition(s, g, s_next, g_next);
  // h = s + g − s' on the goal indices only
  EXPECT_FLOAT_EQ(g_next[0], 1.0f + 0.5f - 1.25f);
  EXPECT_FLOAT_EQ(g_next[1], 2.0f - 0.25f - 1.5f);
  const float d0 = 0.25f, d1 = 0.25f;
  EXPECT_NEAR(dut.IntrinsicReward(s, g, s_next),
              -std::sqrt(d0 * d0 + d1 * d1 + GoalSpace::kEpsilon), 1e-6);
}

TEST(GoalSpaceTest, AbsoluteTransitionKeepsGoal) {
  const GoalSpace dut({1}, {0}, {10}, envs::GoalMode::kAbsolute);
  const float s[] = {0.f, 3.f};
  const float g[] = {7.f};
  const float s_next[] = {0.f, 4.f};
  float g_next[1];
  dut.Transition(s, g, s_next, g_next);
  EXPECT_EQ(g_next[0], 7.f);
  EXPECT_NEAR(dut.IntrinsicReward(s, g, s_next), -std::sqrt(9.f + GoalSpace::kEpsilon), 1e-6);
}

TEST(GoalSpaceTest, RewardGradientMatchesFiniteDifferences) {
  for (const auto mode : {envs::GoalMode::kRelative, envs::GoalMode::kAbsolute}) {
    const GoalSpace dut({0, 1, 2}, {-1, -1, -1}, {1, 1, 1}, mode);
    const float s[] = {0.3f, -0.2f, 0.9f};
    float g[] = {0.1f, 0.4f, -0.6f};
    const float s_next[] = {0.2f, 0.1f, 0.5f};
    float grad[3];
    dut.IntrinsicRewardAndGrad(s, g, s_next, grad);
    for (int i = 0; i < 3; ++i) {
      const float h = 1e-3f;
      const float saved = g[i];
      g[i] = saved + h;
      const double up = dut.IntrinsicReward(s, g, s_next);
      g[i] = saved - h;
      const double down = dut.IntrinsicReward(s, g, s_next);
      g[i] = saved;
      EXPECT_NEAR(grad[i], (up - down) / (2 * h), 2e-3) << "index " << i;
    }
  }
}

TEST(GoalSpaceTest, GradientExistsWhereGoalIsMet) {
  const GoalSpace dut({0}, {-1}, {1}, envs::GoalMode::kAbsolute);
  const float s[] = {0.f};
  const float g[] = {0.5f};
  const float s_next[] = {0.5f};
  float grad[1];
  EXPECT_NEAR(dut.IntrinsicRewardAndGrad(s, g, s_next, grad), -std::sqrt(GoalSpace::kEpsilon),
              1e-7);
  EXPECT_TRUE(std::isfinite(grad[0]));
}

TEST(GoalSpaceTest, RejectsMismatchedBounds) {
  EXPECT_THROW(GoalSpace({0, 1}, {0}, {1, 1}, envs::GoalMode::kRelative), Error);
  EXPECT_THROW(GoalSpace({0}, {1}, {1}, envs::GoalMode::kRelative), Error);
}

}  // namespace
}  // namespace cher::rl
