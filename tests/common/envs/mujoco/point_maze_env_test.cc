// Tests common/envs/mujoco/point_maze_env.cc: conformance, walls, success, and that the task is
// neither trivial nor out of reach.
#include "common/envs/mujoco/point_maze_env.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "common/util/rng.h"
#include "tests/common/envs/conformance.h"

namespace cher::envs {
namespace {

TEST(PointMazeEnvTest, Conformance) {
  testing::RunConformance([] { return std::make_unique<PointMazeEnv>(EnvOptions{}); });
}

TEST(PointMazeEnvTest, MovesAtTheCommandedSpeed) {
  PointMazeEnv dut({});
  Observation obs = Observation::For(dut.spec());
  dut.Reset(1, &obs);
  const double x0 = obs.worker[0];
  dut.Step(std::vector<double>{1.0, 0.0}, &obs);
  EXPECT_NEAR(obs.worker[2], PointMazeEnv::kMaxSpeed, 1e-9);
  EXPECT_NEAR(obs.worker[0] - x0, 0.1 * PointMazeEnv::kMaxSpeed, 1e-9);
  dut.Step(std::vector<double>{-0.5, 0.0}, &obs);
  EXPECT_NEAR(obs.worker[2], -0.5 * PointMazeEnv::kMaxSpeed, 1e-9);
}

TEST(PointMazeEnvTest, WallsStopThePoint) {
  PointMazeEnv dut({});
  Observation obs = Observation::For(dut.spec());
  // up from the start: the wall row's face is at y = 1 (block size 2)
  dut.Reset(1, &obs);
  double y_max = -1.0;
  for (int t = 0; t < 30; ++t) {
    dut.Step(std::vector<double>{0.0, 1.0}, &obs);
    y_max = std::max(y_max, obs.worker[1]);
  }
  EXPECT_GT(y_max, 1.0 - PointMazeEnv::kRadius - 0.05);
  EXPECT_LT(y_max, 1.0 - PointMazeEnv::kRadius + 0.05);
  // right along the corridor: the end wall's face is at x = 5
  dut.Reset(1, &obs);
  double x_max = -1.0;
  for (int t = 0; t < 30; ++t) {
    dut.Step(std::vector<double>{1.0, 0.0}, &obs);
    x_max = std::max(x_max, obs.worker[0]);
  }
  EXPECT_GT(x_max, 5.0 - PointMazeEnv::kRadius - 0.05);
  EXPECT_LT(x_max, 5.0 - PointMazeEnv::kRadius + 0.05);
}

// Steers through the U by waypoints and stops at the target.
double ScriptedEpisodeSuccess(PointMazeEnv& env, int target) {
  Observation obs = Observation::For(env.spec());
  env.SetEvalTarget(target);
  env.Reset(static_cast<uint64_t>(target), &obs);
  const std::vector<std::array<double, 2>> waypoints = {{4, 0}, {4, 4}, {0, 4}};
  const int last = target;  // targets are the waypoints in order
  int next = 0;
  for (int t = 0; t < env.spec().horizon; ++t) {
    const auto& w = waypoints[next];
    const double dx = w[0] - obs.worker[0], dy = w[1] - obs.worker[1];
    if (std::hypot(dx, dy) < 0.3 && next < last) ++next;
    const double scale = 0.1 * PointMazeEnv::kMaxSpeed;
    const StepOutcome out = env.Step(
        std::vector<double>{std::clamp(dx / scale, -1.0, 1.0), std::clamp(dy / scale, -1.0, 1.0)},
        &obs);
    if (out.done || out.truncated) break;
  }
  return env.info()[0];
}

TEST(PointMazeEnvTest, EveryEvaluationTargetIsReachableWithinTheHorizon) {
  PointMazeEnv dut({});
  for (int i = 0; i < 3; ++i) EXPECT_EQ(ScriptedEpisodeSuccess(dut, i), 1.0) << "target " << i;
}

TEST(PointMazeEnvTest, RandomPolicyRarelySucceeds) {
  PointMazeEnv dut({});
  Observation obs = Observation::For(dut.spec());
  Rng rng(17);
  int successes = 0;
  const int episodes = 300;
  for (int e = 0; e < episodes; ++e) {
    dut.SetEvalTarget(e % 3);
    dut.Reset(e, &obs);
    for (int t = 0; t < dut.spec().horizon; ++t) {
      dut.Step(std::vector<double>{rng.Uniform(-1, 1), rng.Uniform(-1, 1)}, &obs);
    }
    successes += dut.info()[0] == 1.0;
  }
  EXPECT_LT(successes, episodes / 10) << successes << " of " << episodes;
}

TEST(PointMazeEnvTest, SuccessFiresAtTheRadius) {
  PointMazeEnv dut({});
  Observation obs = Observation::For(dut.spec());
  dut.SetEvalTarget(0);  // (4, 0)
  dut.Reset(1, &obs);
  dut.SetStateForTest(std::vector<double>{3.0, 0.0}, std::vector<double>{0.0, 0.0}, &obs);
  EXPECT_EQ(dut.info()[0], 1.0);
  EXPECT_DOUBLE_EQ(dut.info()[1], 1.0);
  dut.SetStateForTest(std::vector<double>{3.0 - 1e-9, 0.0}, std::vector<double>{0.0, 0.0}, &obs);
  EXPECT_EQ(dut.info()[0], 0.0);
  EnvOptions wider;
  wider.params["success_radius"] = 2.0;
  PointMazeEnv wide(wider);
  wide.SetEvalTarget(0);
  wide.Reset(1, &obs);
  wide.SetStateForTest(std::vector<double>{2.0, 0.0}, std::vector<double>{0.0, 0.0}, &obs);
  EXPECT_EQ(wide.info()[0], 1.0);
}

TEST(PointMazeEnvTest, HorizonTruncates) {
  EnvOptions options;
  options.horizon = 7;
  PointMazeEnv dut(options);
  Observation obs = Observation::For(dut.spec());
  dut.Reset(1, &obs);
  for (int t = 1; t <= 7; ++t) {
    const StepOutcome out = dut.Step(std::vector<double>{0.1, 0.1}, &obs);
    EXPECT_EQ(out.truncated, t == 7);
    EXPECT_FALSE(out.done);
    if (t == 7) {
      EXPECT_EQ(out.truncation_reason, "horizon");
    }
    EXPECT_DOUBLE_EQ(out.reward, -dut.info()[1]);
  }
}

}  // namespace
}  // namespace cher::envs
