// Tests common/envs/mujoco/step_replay.cc: replays repeat the recorded physics exactly, through
// the environment and through the bare model, which is what cher-bench envs compares.
#include "common/envs/mujoco/step_replay.h"

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/envs/mujoco/mujoco_environment.h"
#include "common/envs/mujoco/mujoco_envs.h"

namespace cher::envs {
namespace {

TEST(StepReplayTest, ReplaysRepeatTheRecordedTrajectoryExactly) {
  for (const auto& make : {&MakePointMaze, &MakeAntGather}) {
    const auto env = make(EnvOptions{});
    auto& mujoco_env = dynamic_cast<MujocoEnvironment&>(*env);
    StepReplay dut(mujoco_env, 1200, 5);
    EXPECT_EQ(dut.steps(), 1200);
    dut.Time();
    EXPECT_TRUE(dut.last_replays_matched()) << env->spec().name;
  }
}

// The overhead itself (at most 10 %) is a benchmark figure, `cher-bench envs` (docs/
// PERFORMANCE.md), not asserted here: speed on a shared machine is no test result. This checks
// what that figure rests on: both paths are timed over the same recorded physics.
TEST(StepReplayTest, TimesEnvironmentAndRawOverTheSamePhysics) {
  for (const auto& make : {&MakePointMaze, &MakeAntMaze, &MakeAntGather}) {
    const auto env = make(EnvOptions{});
    const std::string name = env->spec().name;
    StepReplay dut(dynamic_cast<MujocoEnvironment&>(*env), name == "point-maze" ? 3000 : 100, 3);
    const ReplayTimes times = dut.Time();
    EXPECT_TRUE(dut.last_replays_matched()) << name;
    EXPECT_GT(times.env_s, 0.0) << name;
    EXPECT_GT(times.raw_s, 0.0) << name;
  }
}

}  // namespace
}  // namespace cher::envs
