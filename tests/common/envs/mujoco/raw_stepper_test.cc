// Tests common/envs/mujoco/raw_stepper.cc: the bare model of an environment.
#include "common/envs/mujoco/raw_stepper.h"

#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "common/envs/mujoco/mujoco_environment.h"
#include "common/envs/mujoco/mujoco_envs.h"

namespace cher::envs {
namespace {

TEST(RawStepperTest, StepsTheSameModelAsItsEnvironment) {
  const auto env = MakeAntMaze({});
  auto& mujoco_env = dynamic_cast<MujocoEnvironment&>(*env);
  RawStepper dut(mujoco_env);
  EXPECT_EQ(dut.ctrl_dim(), 8);
  EXPECT_EQ(dut.ctrl_range(0), (std::pair<double, double>{-30.0, 30.0}));
  EXPECT_EQ(dut.ctrl_range(1), (std::pair<double, double>{-30.0, 30.0}));
  // from the environment's initial state and with its controls, the bare model follows it
  Observation obs = Observation::For(env->spec());
  env->Reset(3, &obs);
  dut.SetState(mujoco_env.qpos(), mujoco_env.qvel());
  for (int t = 0; t < 20; ++t) {
    const std::vector<double> action(8, t % 2 == 0 ? 20.0 : -20.0);
    env->Step(action, &obs);
    dut.Step(action);
  }
  ASSERT_EQ(dut.qpos().size(), mujoco_env.qpos().size());
  for (size_t i = 0; i < dut.qpos().size(); ++i) EXPECT_EQ(dut.qpos()[i], mujoco_env.qpos()[i]);
  // and its reset is the model's initial state: the torso back at height 0.75
  dut.Reset();
  EXPECT_EQ(dut.qpos()[2], 0.75);
}

}  // namespace
}  // namespace cher::envs
