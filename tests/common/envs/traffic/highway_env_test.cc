// Tests common/envs/traffic/highway_env.cc.
#include "common/envs/traffic/highway_env.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "common/util/check.h"
#include "tests/common/envs/conformance.h"

namespace cher::envs::traffic {
namespace {

constexpr int kSlot = HighwayEnv::kSlotSize;  // 25 values per slot
constexpr int kFrame = HighwayEnv::kFrameSize;

EnvOptions Short(int warmup, int horizon) {
  EnvOptions options;
  options.horizon = horizon;
  options.params["warmup_steps"] = warmup;
  return options;
}

EnvOptions Recorded(int warmup, int horizon) {
  EnvOptions options = Short(warmup, horizon);
  options.params["record_space_time"] = 1;
  return options;
}

int InfoIndex(const Environment& env, const std::string& name) {
  const auto& names = env.spec().info_names;
  return static_cast<int>(std::find(names.begin(), names.end(), name) - names.begin());
}

// The recorded samples at SUMO time `t` (to 1 µs), by vehicle.
std::map<int, SpaceTimeSample> SamplesAt(const HighwayEnv& env, double t) {
  std::map<int, SpaceTimeSample> at;
  for (const SpaceTimeSample& s : env.space_time()) {
    if (std::abs(s.time_s - t) < 1e-6) at[s.vehicle] = s;
  }
  return at;
}

TEST(HighwayEnvTest, ConformanceShortWarmup) {
  // 300 warm-up SUMO steps (120 s) bring the first controlled vehicles into the zone
  testing::RunConformance([] { return std::make_unique<HighwayEnv>(Short(300, 150)); },
                          {.determinism_steps = 100, .random_steps = 320});
}

TEST(HighwayEnvTest, SpecIsHBaselinesHighwayV1) {
  const HighwayEnv dut(Short(0, 10));
  const EnvSpec& spec = dut.spec();
  EXPECT_EQ(spec.name, "highway");
  // 10 slots × 5 frames × [v, v_lead, h_lead, v_follow, h_follow]
  EXPECT_EQ(spec.obs_dim, 250);
  EXPECT_EQ(spec.action_dim(), 10);
  ASSERT_EQ(spec.goal_dim(), 10);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(spec.goal_indices[i], 25 * i);
    EXPECT_EQ(spec.goal_low[i], 0.0);
    EXPECT_EQ(spec.goal_high[i], 20.0);
    EXPECT_EQ(spec.action_low[i], -0.5);
    EXPECT_EQ(spec.action_high[i], 0.5);
  }
  EXPECT_EQ(spec.goal_mode, GoalMode::kAbsolute);
  EXPECT_EQ(spec.horizon, 10);
  EXPECT_EQ(spec.default_lambda, 0.01);
  EXPECT_FALSE(spec.has_success);
  const HighwayEnv defaults;
  const HighwayConfig& c = defaults.config();
  EXPECT_EQ(c.warmup_steps, 1500);
  EXPECT_EQ(defaults.spec().horizon, 1500);
  EXPECT_DOUBLE_EQ(c.step_length_s, 0.4);
  EXPECT_EQ(c.sims_per_step, 3);
  EXPECT_EQ(c.layout.highway_length_m, 2500.0);
  EXPECT_EQ(c.layout.highway_speed_mps, 30.0);
  EXPECT_EQ(c.layout.slow_length_m, 300.0);
  EXPECT_EQ(c.layout.slow_speed_mps, 6.0);
  EXPECT_EQ(c.inflow_veh_per_h, 2215.0);
  EXPECT_EQ(c.entry_speed_mps, 24.1);
  EXPECT_EQ(c.controlled_every, 12);
  EXPECT_EQ(c.slots, 10);
  EXPECT_EQ(c.zone_start_m, 500.0);
  EXPECT_EQ(c.zone_end_m, 2300.0);
  EXPECT_DOUBLE_EQ(c.noise_std, 0.3);
  EXPECT_DOUBLE_EQ(c.idm.max_accel_mps2, 1.3);
  EXPECT_DOUBLE_EQ(c.idm.comfort_decel_mps2, 2.0);
  EXPECT_TRUE(c.acceleration_penalty);
  EXPECT_FALSE(c.stopping_penalty);
}

TEST(HighwayEnvTest, EachActionAdvancesSumoThreeStepsOf04Seconds) {
  HighwayEnv dut(Recorded(10, 5));
  Observation obs = Observation::For(dut.spec());
  dut.Reset(2, &obs);
  const double t0 = dut.sim_time_s();
  EXPECT_NEAR(t0, 4.0, 1e-9);
  const std::vector<double> action(10, 0.0);
  for (int step = 1; step <= 5; ++step) {
    dut.Step(action, &obs);
    EXPECT_NEAR(dut.sim_time_s(), t0 + 1.2 * step, 1e-9);
  }
  // every SUMO step is recorded: three per action, 0.4 s apart
  std::set<long> times;
  for (const SpaceTimeSample& s : dut.space_time()) times.insert(std::lround(s.time_s * 10.0));
  ASSERT_EQ(times.size(), 15u);
  long expected = std::lround(t0 * 10.0) + 4;
  for (long t : times) {
    EXPECT_EQ(t, expected);
    expected += 4;
  }
}

TEST(HighwayEnvTest, TheSlowStretchIs300MetresAt6MetresPerSecond) {
  EnvOptions options = Recorded(400, 100);  // 160 s + 120 s: the first vehicles reach the end
  options.params["record_warmup"] = 1;
  options.params["controlled_as_human"] = 1;
  HighwayEnv dut(options);
  Observation obs = Observation::For(dut.spec());
  dut.Reset(5, &obs);
  const std::vector<double> action(10, 0.0);
  for (int step = 0; step < 100; ++step) dut.Step(action, &obs);
  double furthest = 0.0;
  double fastest_before = 0.0;
  double fastest_on_slow = 0.0;
  for (const SpaceTimeSample& s : dut.space_time()) {
    furthest = std::max(furthest, s.position_m);
    if (s.position_m > 2300.0 && s.position_m < 2500.0) {
      fastest_before = std::max(fastest_before, s.speed_mps);
    }
    // 50 m past the edge's start: braking in from 30 m/s at 7.5 m/s² is over
    if (s.position_m > 2550.0) fastest_on_slow = std::max(fastest_on_slow, s.speed_mps);
  }
  // the road ends at 2800 m; a vehicle at 6 m/s moves 2.4 m per SUMO step
  EXPECT_LE(furthest, 2800.0 + 1e-9);
  EXPECT_GT(furthest, 2797.0);
  EXPECT_GT(fastest_before, 20.0);
  EXPECT_LE(fastest_on_slow, 6.0 + 1e-9);
  EXPECT_GT(fastest_on_slow, 5.0);
  EXPECT_GT(dut.info()[InfoIndex(dut, "outflow_veh_per_h")], 0.0);
}

// 0.1·mean(v)² over 500 ≤ x ≤ 2300 m, minus Σa² of the slots' accelerations in the last SUMO step
// (h-baselines' get_rl_accel shift below 0.2 m/s included), minus 5 per slot at ≤ 1 m/s when the
// stopping penalty is on; recomputed from the recorded state of every SUMO step.
TEST(HighwayEnvTest, RewardIsHBaselinesHighwayV1OnTheRecordedState) {
  for (const bool stopping : {false, true}) {
    EnvOptions options = Recorded(400, 80);
    if (stopping) {
      options.params["stopping_penalty"] = 1;
      options.params["acceleration_penalty"] = 0;
    }
    HighwayEnv dut(options);
    Observation obs = Observation::For(dut.spec());
    dut.Reset(6, &obs);
    std::vector<double> action(10);
    int penalised_steps = 0;
    for (int step = 0; step < 80; ++step) {
      for (int s = 0; s < 10; ++s) {
        // braking hard brings slotted vehicles to a crawl (stopping penalty, low-speed shift)
        action[s] = stopping ? -0.5 : (step % 3 == 0 ? -0.4 : 0.3) + 0.01 * s;
      }
      const std::vector<int> slots(dut.slot_vehicles().begin(), dut.slot_vehicles().end());
      const StepOutcome out = dut.Step(action, &obs);
      ASSERT_FALSE(out.truncated && out.truncation_reason != "horizon");
      const double t = dut.sim_time_s();
      const auto now = SamplesAt(dut, t);
      const auto before = SamplesAt(dut, t - 0.4);
      double sum = 0.0;
      int n = 0;
      for (const auto& [k, sample] : now) {
        if (sample.position_m >= 500.0 && sample.position_m <= 2300.0) {
          sum += sample.speed_mps;
          ++n;
        }
      }
      ASSERT_GT(n, 0);
      double expected = 0.1 * (sum / n) * (sum / n);
      double penalty = 0.0;
      for (int s = 0; s < 10; ++s) {
        if (slots[s] < 0) continue;
        double a = action[s];
        const double v = before.at(slots[s]).speed_mps;
        if (v < 0.2) a += 0.5 - v / 0.4;
        if (!stopping) penalty += a * a;
        if (stopping && now.at(slots[s]).speed_mps <= 1.0) penalty += 5.0;
      }
      penalised_steps += penalty > 0.0 ? 1 : 0;
      expected -= penalty;
      EXPECT_NEAR(out.reward, expected, 1e-9) << "step " << step << " stopping " << stopping;
    }
    EXPECT_GT(penalised_steps, stopping ? 5 : 50);
  }
}

TEST(HighwayEnvTest, FramesAreNewestFirstAndFollowTheirVehicle) {
  HighwayEnv dut(Recorded(400, 60));
  Observation obs = Observation::For(dut.spec());
  ASSERT_EQ(obs.worker.size(), 250u);
  dut.Reset(7, &obs);
  // the warm-up leaves a full history: 5 frames with a leader and a follower for every slot
  int slotted_at_reset = 0;
  for (int s = 0; s < 10; ++s) {
    if (dut.slot_vehicles()[s] < 0) continue;
    ++slotted_at_reset;
    for (int f = 0; f < 5; ++f) {
      EXPECT_GT(obs.worker[s * kSlot + f * kFrame + 2], 0.0) << "slot " << s << " frame " << f;
      EXPECT_GT(obs.worker[s * kSlot + f * kFrame + 4], 0.0) << "slot " << s << " frame " << f;
    }
  }
  EXPECT_GT(slotted_at_reset, 0);
  std::map<int, std::vector<double>> previous;  // vehicle -> its 25 values
  const std::vector<double> action(10, 0.1);
  int compared = 0;
  for (int step = 0; step < 60; ++step) {
    dut.Step(action, &obs);
    const auto now = SamplesAt(dut, dut.sim_time_s());
    std::map<int, std::vector<double>> current;
    for (int s = 0; s < 10; ++s) {
      const int k = dut.slot_vehicles()[s];
      if (k < 0) continue;
      const double* block = obs.worker.data() + s * kSlot;
      current[k].assign(block, block + kSlot);
      // frame 0 is this step's state of the slot's vehicle
      EXPECT_EQ(block[0], now.at(k).speed_mps);
      const auto it = previous.find(k);
      if (it == previous.end()) continue;
      // the previous action's frames moved back by one, whatever slot the vehicle had then
      for (int i = 0; i < kSlot - kFrame; ++i) EXPECT_EQ(block[kFrame + i], it->second[i]);
      ++compared;
    }
    previous = std::move(current);
  }
  EXPECT_GT(compared, 200);
}

TEST(HighwayEnvTest, SlotsHoldTheFrontMostControlledVehiclesInRoadOrder) {
  HighwayEnv dut(Short(400, 300));
  Observation obs = Observation::For(dut.spec());
  dut.Reset(3, &obs);
  std::vector<double> action(10, 0.2);
  std::vector<int> previous(dut.slot_vehicles().begin(), dut.slot_vehicles().end());
  int occupied_steps = 0;
  int moved_up = 0;
  for (int step = 0; step < 300; ++step) {
    const StepOutcome out = dut.Step(action, &obs);
    const auto slots = dut.slot_vehicles();
    bool empty_seen = false;
    for (int s = 0; s < 10; ++s) {
      const double* block = obs.worker.data() + kSlot * s;
      if (slots[s] < 0) {
        empty_seen = true;
        for (int i = 0; i < kSlot; ++i) EXPECT_EQ(block[i], 0.0) << "empty slot " << s;
        continue;
      }
      ++occupied_steps;
      EXPECT_FALSE(empty_seen) << "occupied slot " << s << " after an empty one";
      EXPECT_EQ(slots[s] % 12, 11) << "slot " << s << " holds an uncontrolled vehicle";
      if (s > 0) {
        EXPECT_GT(slots[s], slots[s - 1]) << "slot " << s << " is ahead of slot " << s - 1;
      }
      EXPECT_GT(block[2], 0.0) << "leader gap";
      // a vehicle only ever moves towards slot 0
      for (int t = 0; t < s; ++t) EXPECT_NE(previous[t], slots[s]);
      if (s + 1 < 10 && previous[s + 1] == slots[s]) ++moved_up;
    }
    previous.assign(slots.begin(), slots.end());
    if (out.truncated) break;
  }
  EXPECT_GT(occupied_steps, 1000);
  EXPECT_GT(moved_up, 0);
}

TEST(HighwayEnvTest, AMissingNeighbourReadsTheTopSpeedAndTheRoadLength) {
  // one vehicle a minute: a controlled vehicle enters the zone before its follower enters the
  // road, and leaves it after its leader left the road
  EnvOptions options = Short(1600, 100);
  options.params["inflow_veh_per_h"] = 60;
  HighwayEnv dut(options);
  Observation obs = Observation::For(dut.spec());
  dut.Reset(8, &obs);
  const std::vector<double> action(10, 0.0);
  int no_leader = 0;
  int no_follower = 0;
  for (int step = 0; step < 100; ++step) {
    dut.Step(action, &obs);
    if (dut.slot_vehicles()[0] < 0) continue;
    const double* f = obs.worker.data();
    if (f[2] == 2800.0) {
      EXPECT_EQ(f[1], 30.0);
      ++no_leader;
    } else {
      EXPECT_LT(f[2], 2800.0);
    }
    if (f[4] == 2800.0) {
      EXPECT_EQ(f[3], 30.0);
      ++no_follower;
    }
  }
  EXPECT_GT(no_leader, 0);
  EXPECT_GT(no_follower, 0);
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
  EXPECT_NEAR(dut.sim_time_s(), 600.0, 1e-9);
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
            << info[InfoIndex(dut, "vehicles")] << ", emergency brakes "
            << info[InfoIndex(dut, "emergency_brakes")] << ", safety interventions "
            << info[InfoIndex(dut, "safety_interventions")] << "\n";
  EXPECT_EQ(out.truncation_reason, "horizon");
  EXPECT_EQ(steps, 1500);
  // 600 s of warm-up, then 1500 actions of 1.2 s
  EXPECT_NEAR(dut.sim_time_s(), 2400.0, 1e-6);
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
