// Tests common/envs/traffic/highway_env.cc.
#include "common/envs/traffic/highway_env.h"

#include <algorithm>
#include <iostream>
#include <string>

#include <gtest/gtest.h>

#include "common/util/check.h"
#include "tests/common/envs/conformance.h"

namespace cher::envs::traffic {
namespace {

EnvOptions Short(int warmup, int horizon) {
  EnvOptions options;
  options.horizon = horizon;
  options.params["warmup_steps"] = warmup;
  return options;
}

int InfoIndex(const Environment& env, const std::string& name) {
  const auto& names = env.spec().info_names;
  return static_cast<int>(std::find(names.begin(), names.end(), name) - names.begin());
}

TEST(HighwayEnvTest, ConformanceShortWarmup) {
  // 300 warm-up steps (120 s) bring the first controlled vehicles into the zone
  testing::RunConformance([] { return std::make_unique<HighwayEnv>(Short(300, 150)); },
                          {.determinism_steps = 100, .random_steps = 320});
}

TEST(HighwayEnvTest, SpecMatchesThePaper) {
  const HighwayEnv dut(Short(0, 10));
  const EnvSpec& spec = dut.spec();
  EXPECT_EQ(spec.name, "highway");
  EXPECT_EQ(spec.obs_dim, 50);
  EXPECT_EQ(spec.action_dim(), 10);
  EXPECT_EQ(spec.goal_dim(), 10);
  EXPECT_EQ(spec.goal_indices[3], 15);
  EXPECT_EQ(spec.goal_high[0], 20.0);
  EXPECT_EQ(spec.goal_mode, GoalMode::kAbsolute);
  EXPECT_EQ(spec.horizon, 10);
  const HighwayEnv defaults;
  EXPECT_EQ(defaults.config().warmup_steps, 1500);
  EXPECT_EQ(defaults.spec().horizon, 1500);
  EXPECT_DOUBLE_EQ(defaults.config().step_length_s, 0.4);
}

TEST(HighwayEnvTest, SlotsHoldControlledVehiclesInTheZoneAndEmptySlotsObserveZeros) {
  HighwayEnv dut(Short(400, 300));
  Observation obs = Observation::For(dut.spec());
  dut.Reset(3, &obs);
  std::vector<double> action(10, 0.2);
  std::vector<int> previous(dut.slot_vehicles().begin(), dut.slot_vehicles().end());
  int occupied_steps = 0;
  int kept = 0;
  for (int step = 0; step < 300; ++step) {
    const StepOutcome out = dut.Step(action, &obs);
    const auto slots = dut.slot_vehicles();
    for (int s = 0; s < 10; ++s) {
      const double* frame = obs.worker.data() + 5 * s;
      if (slots[s] < 0) {
        for (int i = 0; i < 5; ++i) EXPECT_EQ(frame[i], 0.0) << "empty slot " << s;
        continue;
      }
      ++occupied_steps;
      EXPECT_EQ(slots[s] % 12, 11) << "slot " << s << " holds an uncontrolled vehicle";
      EXPECT_GT(frame[2], 0.0) << "leader gap";
      // a vehicle never moves to another slot
      for (int t = 0; t < 10; ++t) {
        if (t != s) {
          EXPECT_NE(previous[t], slots[s]);
        }
      }
      kept += previous[s] == slots[s] ? 1 : 0;
    }
    previous.assign(slots.begin(), slots.end());
    if (out.truncated) break;
  }
  EXPECT_GT(occupied_steps, 300);
  EXPECT_GT(kept, occupied_steps * 9 / 10);
}

TEST(HighwayEnvTest, EmptySlotActionsAreIgnored) {
  const auto run = [](double empty_slot_action) {
    HighwayEnv dut(Short(400, 100));
    Observation obs = Observation::For(dut.spec());
    dut.Reset(4, &obs);
    std::vector<double> trace;
    std::vector<double> action(10);
    for (int step = 0; step < 100; ++step) {
      for (int s = 0; s < 10; ++s) {
        action[s] = dut.slot_vehicles()[s] >= 0 ? 0.4 : empty_slot_action;
      }
      const StepOutcome out = dut.Step(action, &obs);
      trace.insert(trace.end(), obs.worker.begin(), obs.worker.end());
      trace.push_back(out.reward);
    }
    return trace;
  };
  EXPECT_EQ(run(-0.5), run(0.5));
}

TEST(HighwayEnvTest, DefaultsFormCongestionWavesWithoutFaults) {
  EnvOptions human;
  human.params["controlled_as_human"] = 1;
  HighwayEnv dut(human);
  Observation obs = Observation::For(dut.spec());
  dut.Reset(1, &obs);
  std::vector<double> action(10, 0.0);
  StepOutcome out;
  int steps = 0;
  while (!out.truncated) {
    out = dut.Step(action, &obs);
    ++steps;
  }
  const auto info = dut.info();
  std::cout << "highway all-human: mean speed " << info[InfoIndex(dut, "episode_speed_mean_mps")]
            << " m/s, std " << info[InfoIndex(dut, "episode_speed_std_mps")] << " m/s, min "
            << info[InfoIndex(dut, "episode_speed_min_mps")] << " m/s, outflow "
            << info[InfoIndex(dut, "outflow_veh_per_h")] << " veh/h, vehicles "
            << info[InfoIndex(dut, "vehicles")] << "\n";
  EXPECT_EQ(out.truncation_reason, "horizon");
  EXPECT_EQ(steps, 1500);
  EXPECT_EQ(info[InfoIndex(dut, "success")], 1.0);
  EXPECT_EQ(info[InfoIndex(dut, "collisions")], 0.0);
  EXPECT_EQ(info[InfoIndex(dut, "teleports")], 0.0);
  // the 6 m/s stretch carries fewer than the 2215 veh/h that enter: the road congests
  EXPECT_LT(info[InfoIndex(dut, "outflow_veh_per_h")], 2215.0);
  EXPECT_GT(info[InfoIndex(dut, "outflow_veh_per_h")], 500.0);
  EXPECT_LT(info[InfoIndex(dut, "episode_speed_min_mps")], 1.0);
  EXPECT_GT(info[InfoIndex(dut, "episode_speed_std_mps")], 1.0);
}

TEST(HighwayEnvTest, BadOptionsAreRejectedByName) {
  EnvOptions options;
  options.params["slots"] = 4;
  EXPECT_THROW(HighwayEnv{options}, Error);
  HighwayEnv dut(Short(0, 5));
  Observation obs = Observation::For(dut.spec());
  dut.Reset(1, &obs);
  std::vector<double> short_action(3, 0.0);
  EXPECT_THROW(dut.Step(short_action, &obs), Error);
}

}  // namespace
}  // namespace cher::envs::traffic
