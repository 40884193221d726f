// Tests common/envs/mujoco/step_replay.cc: replays repeat the recorded physics exactly, and an
// environment step costs at most 10 % more than the bare frame_skip × mj_step of its model.
#include "common/envs/mujoco/step_replay.h"

#include <algorithm>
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

TEST(StepReplayTest, EnvironmentOverheadIsAtMostTenPercent) {
  for (const auto& make : {&MakePointMaze, &MakeAntMaze, &MakeAntGather}) {
    const auto env = make(EnvOptions{});
    const std::string name = env->spec().name;
    StepReplay dut(dynamic_cast<MujocoEnvironment&>(*env), name == "point-maze" ? 30000 : 500, 3);
    // interleaved repetitions of the same physics; the median ratio resists a shared machine
    std::vector<double> ratios;
    for (int rep = 0; rep < 7; ++rep) {
      const ReplayTimes times = dut.Time();
      ASSERT_TRUE(dut.last_replays_matched()) << name;
      ratios.push_back(times.env_s / times.raw_s);
    }
    std::sort(ratios.begin(), ratios.end());
    const double median = ratios[ratios.size() / 2];
    RecordProperty(name + "_overhead_ratio", std::to_string(median));
    EXPECT_LE(median, 1.10) << name << ": an environment step costs " << median
                            << "× the bare frame_skip × mj_step";
  }
}

}  // namespace
}  // namespace cher::envs
