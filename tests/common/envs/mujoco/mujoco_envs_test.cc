// Tests common/envs/mujoco/mujoco_envs.cc: the factories and the raw reference, and that an
// environment step costs at most 10 % more than the bare frame_skip × mj_step of its model.
#include "common/envs/mujoco/mujoco_envs.h"

#include <algorithm>
#include <chrono>
#include <vector>

#include <gtest/gtest.h>

#include "common/envs/mujoco/mujoco_environment.h"
#include "common/util/rng.h"

namespace cher::envs {
namespace {

// Seconds for `steps` environment steps with random actions, resetting at episode ends.
double TimeEnv(Environment& env, const std::vector<std::vector<double>>& actions) {
  Observation obs = Observation::For(env.spec());
  env.Reset(1, &obs);
  const auto start = std::chrono::steady_clock::now();
  uint64_t seed = 1;
  for (const auto& a : actions) {
    const StepOutcome out = env.Step(a, &obs);
    if (out.done || out.truncated) env.Reset(++seed, &obs);
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Seconds for the same number of bare steps, resetting as often as the horizon would.
double TimeRaw(RawStepper& raw, const std::vector<std::vector<double>>& ctrls, int horizon) {
  raw.Reset();
  const auto start = std::chrono::steady_clock::now();
  int t = 0;
  for (const auto& c : ctrls) {
    raw.Step(c);
    if (++t == horizon) {
      raw.Reset();
      t = 0;
    }
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

TEST(MujocoEnvsTest, FactoriesBuildTheirTasks) {
  EXPECT_EQ(MakePointMaze({})->spec().name, "point-maze");
  EXPECT_EQ(MakeAntMaze({})->spec().name, "ant-maze");
  EXPECT_EQ(MakeAntFourRooms({})->spec().name, "ant-four-rooms");
  EXPECT_EQ(MakeAntGather({})->spec().name, "ant-gather");
}

TEST(MujocoEnvsTest, RawStepperStepsTheSameModel) {
  const auto env = MakeAntMaze({});
  RawStepper dut(dynamic_cast<const MujocoEnvironment&>(*env));
  EXPECT_EQ(dut.ctrl_dim(), 8);
  EXPECT_EQ(dut.ctrl_range(0), (std::pair<double, double>{-30.0, 30.0}));
  dut.Reset();
  dut.Step(std::vector<double>(8, 1.0));
}

TEST(MujocoEnvsTest, EnvironmentOverheadIsAtMostTenPercent) {
  for (const auto& make : {&MakePointMaze, &MakeAntMaze}) {
    const auto env = make(EnvOptions{});
    const EnvSpec& spec = env->spec();
    RawStepper raw(dynamic_cast<const MujocoEnvironment&>(*env));
    const int steps = spec.name == "point-maze" ? 40000 : 300;
    Rng rng(3);
    std::vector<std::vector<double>> actions(steps, std::vector<double>(spec.action_dim()));
    std::vector<std::vector<double>> ctrls = actions;
    for (int t = 0; t < steps; ++t) {
      for (int i = 0; i < spec.action_dim(); ++i) {
        const double u = rng.Uniform();
        actions[t][i] = spec.action_low[i] + u * (spec.action_high[i] - spec.action_low[i]);
        const auto [lo, hi] = raw.ctrl_range(i);
        ctrls[t][i] = lo + u * (hi - lo);
      }
    }
    // interleaved repetitions; the median ratio resists the noise of a shared machine
    std::vector<double> ratios;
    for (int rep = 0; rep < 7; ++rep) {
      const double raw_s = TimeRaw(raw, ctrls, spec.horizon);
      const double env_s = TimeEnv(*env, actions);
      ratios.push_back(env_s / raw_s);
    }
    std::sort(ratios.begin(), ratios.end());
    const double median = ratios[ratios.size() / 2];
    RecordProperty(spec.name + "_overhead_ratio", std::to_string(median));
    EXPECT_LE(median, 1.10) << spec.name << ": env step costs " << median << "× the raw step";
  }
}

}  // namespace
}  // namespace cher::envs
