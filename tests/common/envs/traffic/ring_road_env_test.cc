// Tests common/envs/traffic/ring_road_env.cc.
#include "common/envs/traffic/ring_road_env.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include <gtest/gtest.h>
#include <libsumo/libsumo.h>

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

// Figures of one episode under a policy: the per-step spread of speeds across vehicles
// (averaged over steps), the minimum speed, the episode's mean speed, and what a caller checks.
struct EpisodeFigures {
  double mean_step_std = 0.0;
  double min_speed = 1e9;
  double mean_speed = 0.0;
  double max_step_std = 0.0;
  int min_vehicles = 1 << 30;
  int max_vehicles = 0;
  double teleports = 0.0;
  double collisions = 0.0;
  int steps = 0;
};

template <typename Policy>
EpisodeFigures RunEpisode(RingRoadEnv& dut, uint64_t seed, Policy policy) {
  Observation obs = Observation::For(dut.spec());
  dut.Reset(seed, &obs);
  EpisodeFigures f;
  const int std_i = InfoIndex(dut, "speed_std_mps");
  const int min_i = InfoIndex(dut, "speed_min_mps");
  const int veh_i = InfoIndex(dut, "vehicles");
  double action = 0.0;
  while (true) {
    action = policy(obs);
    const StepOutcome out = dut.Step({&action, 1}, &obs);
    const auto info = dut.info();
    f.mean_step_std += info[std_i];
    f.max_step_std = std::max(f.max_step_std, info[std_i]);
    f.min_speed = std::min(f.min_speed, info[min_i]);
    f.min_vehicles = std::min(f.min_vehicles, static_cast<int>(info[veh_i]));
    f.max_vehicles = std::max(f.max_vehicles, static_cast<int>(info[veh_i]));
    ++f.steps;
    if (out.done || out.truncated) {
      EXPECT_EQ(out.truncation_reason, "horizon");
      break;
    }
  }
  f.mean_step_std /= f.steps;
  f.mean_speed = dut.info()[InfoIndex(dut, "episode_speed_mean_mps")];
  f.teleports = dut.info()[InfoIndex(dut, "teleports")];
  f.collisions = dut.info()[InfoIndex(dut, "collisions")];
  return f;
}

TEST(RingRoadEnvTest, ConformanceShortWarmup) {
  testing::RunConformance([] { return std::make_unique<RingRoadEnv>(Short(50, 300)); },
                          {.determinism_steps = 150, .random_steps = 700});
}

TEST(RingRoadEnvTest, ConformanceRealDefaults) {
  RingRoadEnv defaults;
  EXPECT_EQ(defaults.config().warmup_steps, 1500);  // the paper's
  EXPECT_EQ(defaults.spec().horizon, 1500);
  testing::RunConformance([] { return std::make_unique<RingRoadEnv>(); },
                          {.determinism_steps = 200, .random_steps = 3000});
}

TEST(RingRoadEnvTest, SpecMatchesThePaper) {
  const RingRoadEnv dut(Short(0, 10));
  const EnvSpec& spec = dut.spec();
  EXPECT_EQ(spec.name, "ring");
  EXPECT_EQ(spec.obs_dim, 25);
  EXPECT_EQ(spec.action_low, std::vector<double>{-0.5});
  EXPECT_EQ(spec.action_high, std::vector<double>{0.5});
  EXPECT_EQ(spec.goal_indices, std::vector<int>{0});
  EXPECT_EQ(spec.goal_high, std::vector<double>{10.0});
  EXPECT_EQ(spec.goal_mode, GoalMode::kAbsolute);
  EXPECT_DOUBLE_EQ(dut.config().step_length_s, 0.2);
}

TEST(RingRoadEnvTest, RewardIsMeanSpeedSquaredLessTheAccelerationAndStoppingPenalties) {
  // from rest (no warm-up): one step at +0.5 m/s² leaves the controlled vehicle at 0.1 m/s
  for (const bool penalties : {true, false}) {
    EnvOptions options = Short(0, 10);
    options.params["acceleration_penalty"] = penalties;
    options.params["stopping_penalty"] = penalties;
    RingRoadEnv dut(options);
    Observation obs = Observation::For(dut.spec());
    dut.Reset(2, &obs);
    const double action = 0.5;
    const StepOutcome out = dut.Step({&action, 1}, &obs);
    double mean = 0.0;
    for (double v : dut.speeds_mps()) mean += v / static_cast<double>(dut.speeds_mps().size());
    ASSERT_LE(dut.speeds_mps()[0], 1.0);
    const double expected = 0.1 * mean * mean - (penalties ? 0.5 * 0.5 + 5.0 : 0.0);
    EXPECT_NEAR(out.reward, expected, 1e-9) << "penalties " << penalties;
  }
  // moving at the horizon's end, above 1 m/s with zero action: no stopping penalty
  RingRoadEnv moving(Short(200, 10));
  Observation obs = Observation::For(moving.spec());
  moving.Reset(3, &obs);
  const double hold = 0.0;
  ASSERT_GT(obs.worker[0], 1.0);
  const StepOutcome out = moving.Step({&hold, 1}, &obs);
  double mean = 0.0;
  for (double v : moving.speeds_mps()) mean += v / static_cast<double>(moving.speeds_mps().size());
  EXPECT_NEAR(out.reward, 0.1 * mean * mean, 1e-9);
}

TEST(RingRoadEnvTest, LengthDrawIsSeededAndInRange) {
  RingRoadEnv dut(Short(0, 10));
  Observation obs = Observation::For(dut.spec());
  const int length_i = InfoIndex(dut, "ring_length_m");
  std::vector<double> lengths;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    dut.Reset(seed, &obs);
    lengths.push_back(dut.info()[length_i]);
    EXPECT_GE(lengths.back(), 220.0);
    EXPECT_LE(lengths.back(), 270.0);
  }
  dut.Reset(3, &obs);
  EXPECT_EQ(dut.info()[length_i], lengths[2]);
  std::sort(lengths.begin(), lengths.end());
  EXPECT_EQ(std::unique(lengths.begin(), lengths.end()), lengths.end()) << "repeated lengths";
}

TEST(RingRoadEnvTest, NoiseIsSeeded) {
  // one fixed length, so only the drivers' noise can tell two seeds apart
  EnvOptions options = Short(50, 200);
  options.params["length_min_m"] = 240.0;
  options.params["length_max_m"] = 240.0;
  RingRoadEnv dut(options);
  const auto speeds_after = [&dut](uint64_t seed) {
    Observation obs = Observation::For(dut.spec());
    dut.Reset(seed, &obs);
    const double action = 0.0;
    for (int step = 0; step < 100; ++step) dut.Step({&action, 1}, &obs);
    return std::vector<double>(dut.speeds_mps().begin(), dut.speeds_mps().end());
  };
  const std::vector<double> first = speeds_after(7);
  EXPECT_EQ(dut.info()[InfoIndex(dut, "ring_length_m")], 240.0);
  EXPECT_EQ(speeds_after(7), first);
  EXPECT_NE(speeds_after(8), first);
}

TEST(RingRoadEnvTest, ObservationAgreesWithSumo) {
  RingRoadEnv dut(Short(200, 100));
  Observation obs = Observation::For(dut.spec());
  dut.Reset(5, &obs);
  const double action = 0.3;
  for (int step = 0; step < 50; ++step) {
    dut.Step({&action, 1}, &obs);
    // our ring coordinates against SUMO's own leader and follower search (minGap is 0)
    const auto leader = libsumo::Vehicle::getLeader("c0", 200.0);
    const auto follower = libsumo::Vehicle::getFollower("c0", 200.0);
    ASSERT_EQ(leader.first, "h1");
    ASSERT_EQ(follower.first, "h21");
    EXPECT_NEAR(obs.worker[0], libsumo::Vehicle::getSpeed("c0"), 1e-12);
    EXPECT_NEAR(obs.worker[1], libsumo::Vehicle::getSpeed("h1"), 1e-12);
    EXPECT_NEAR(obs.worker[2], leader.second, 1e-6);
    EXPECT_NEAR(obs.worker[3], libsumo::Vehicle::getSpeed("h21"), 1e-12);
    EXPECT_NEAR(obs.worker[4], follower.second, 1e-6);
  }
  // frames move back by one each step: the previous newest frame is now the second
  std::vector<double> before(obs.worker.begin(), obs.worker.begin() + 5);
  dut.Step({&action, 1}, &obs);
  EXPECT_EQ(std::vector<double>(obs.worker.begin() + 5, obs.worker.begin() + 10), before);
}

TEST(RingRoadEnvTest, AllHumanRingFormsStopAndGoWaves) {
  // the noise-free ring stays in uniform flow over its first 150 s (750 steps)
  EnvOptions calm = Short(0, 750);
  calm.params["controlled_as_human"] = 1;
  calm.params["noise_std"] = 0.0;
  RingRoadEnv uniform(calm);
  const EpisodeFigures flat = RunEpisode(uniform, 11, [](const Observation&) { return 0.0; });

  // with the paper's noise and 1500 warm-up steps, waves: stops and a wide spread
  EnvOptions human;
  human.params["controlled_as_human"] = 1;
  human.params["warmup_steps"] = 1500;
  RingRoadEnv dut(human);
  const EpisodeFigures waves = RunEpisode(dut, 11, [](const Observation&) { return 0.0; });
  std::cout << "noise-free first 150 s: max step std " << flat.max_step_std
            << " m/s; all-human after warm-up: mean step std " << waves.mean_step_std
            << " m/s, min speed " << waves.min_speed << " m/s, mean speed " << waves.mean_speed
            << " m/s\n";
  EXPECT_LT(flat.max_step_std, 0.01);
  EXPECT_LT(waves.min_speed, 0.3);
  EXPECT_GT(waves.mean_step_std, 1.0);
  EXPECT_GT(waves.mean_step_std, 100.0 * flat.max_step_std);
  EXPECT_EQ(waves.min_vehicles, 22);
  EXPECT_EQ(waves.max_vehicles, 22);
  EXPECT_EQ(waves.teleports, 0.0);
  EXPECT_EQ(waves.collisions, 0.0);
}

TEST(RingRoadEnvTest, ConstantSpeedControllerLowersTheSpread) {
  // after 1500 warm-up steps, when the waves are grown
  EnvOptions human;
  human.params["controlled_as_human"] = 1;
  human.params["warmup_steps"] = 1500;
  RingRoadEnv baseline_env(human);
  const EpisodeFigures baseline =
      RunEpisode(baseline_env, 21, [](const Observation&) { return 0.0; });

  // hold 4 m/s with a proportional acceleration, within the ±0.5 m/s² bound
  EnvOptions controlled;
  controlled.params["warmup_steps"] = 1500;
  RingRoadEnv dut(controlled);
  const EpisodeFigures held = RunEpisode(dut, 21, [](const Observation& obs) {
    return std::clamp(0.5 * (4.0 - obs.worker[0]), -0.5, 0.5);
  });
  std::cout << "all-human: mean step std " << baseline.mean_step_std << " m/s, mean speed "
            << baseline.mean_speed << "; constant 4 m/s controller: mean step std "
            << held.mean_step_std << " m/s, mean speed " << held.mean_speed << "\n";
  EXPECT_LT(held.mean_step_std, 0.5 * baseline.mean_step_std);
  EXPECT_GT(held.min_speed, baseline.min_speed);
  EXPECT_EQ(held.min_vehicles, 22);
  EXPECT_EQ(held.max_vehicles, 22);
  EXPECT_EQ(held.teleports, 0.0);
}

TEST(RingRoadEnvTest, SpaceTimeRecordIsWrittenAtEpisodeEnd) {
  const std::string path =
      ::testing::TempDir() + "/ring_space_time_" + std::to_string(::getpid()) + ".csv";
  EnvOptions options = Short(10, 20);
  options.params["record_space_time"] = 1;
  RingRoadEnv dut(options);
  dut.SetSpaceTimePath(path);
  Observation obs = Observation::For(dut.spec());
  dut.Reset(2, &obs);
  const double action = 0.0;
  StepOutcome out;
  while (!out.truncated) out = dut.Step({&action, 1}, &obs);
  std::ifstream in(path);
  ASSERT_TRUE(in.good()) << path;
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "time_s,vehicle,position_m,speed_mps,controlled");
  int rows = 0;
  const double length = dut.info()[InfoIndex(dut, "ring_length_m")];
  while (std::getline(in, line)) {
    double t = 0, pos = 0, v = 0;
    int vehicle = 0, controlled = 0;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%d,%lf,%lf,%d", &t, &vehicle, &pos, &v, &controlled),
              5);
    EXPECT_GE(pos, 0.0);
    EXPECT_LT(pos, length);
    EXPECT_EQ(controlled, vehicle == 0 ? 1 : 0);
    ++rows;
  }
  EXPECT_EQ(rows, 22 * 20);
  EXPECT_EQ(dut.space_time().size(), 22u * 20u);
  std::filesystem::remove(path);
}

TEST(RingRoadEnvTest, SecondInstanceTakesSumoOverAndTheFirstMustReset) {
  RingRoadEnv first(Short(5, 50));
  RingRoadEnv second(Short(5, 50));
  Observation obs = Observation::For(first.spec());
  const double action = 0.0;
  first.Reset(1, &obs);
  first.Step({&action, 1}, &obs);
  second.Reset(1, &obs);
  second.Step({&action, 1}, &obs);
  EXPECT_THROW(first.Step({&action, 1}, &obs), Error);
  first.Reset(1, &obs);
  EXPECT_NO_THROW(first.Step({&action, 1}, &obs));
}

TEST(RingRoadEnvTest, ProcessesRunSideBySide) {
  // three processes with their own simulation each; none may disturb another
  std::vector<pid_t> children;
  for (int c = 0; c < 3; ++c) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      int code = 1;
      try {
        RingRoadEnv dut(Short(100, 200));
        Observation obs = Observation::For(dut.spec());
        dut.Reset(7, &obs);
        const double action = 0.1;
        StepOutcome out;
        while (!out.truncated) out = dut.Step({&action, 1}, &obs);
        code = out.truncation_reason == "horizon" ? 0 : 2;
      } catch (const std::exception& e) {
        std::cerr << e.what() << "\n";
      }
      ::_exit(code);
    }
    children.push_back(pid);
  }
  for (pid_t pid : children) {
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "status " << status;
  }
}

// Breaks the running simulation with `sabotage`, then expects the next step to end the episode
// as truncated for `reason`, without a crash, and a reset to recover.
template <typename Sabotage>
void ExpectFaultTruncates(Sabotage sabotage, const std::string& reason) {
  RingRoadEnv dut(Short(20, 100));
  Observation obs = Observation::For(dut.spec());
  dut.Reset(3, &obs);
  const double action = 0.0;
  dut.Step({&action, 1}, &obs);
  sabotage();
  StepOutcome out;
  for (int step = 0; step < 5 && !out.truncated; ++step) out = dut.Step({&action, 1}, &obs);
  EXPECT_TRUE(out.truncated);
  EXPECT_EQ(out.truncation_reason, reason);
  EXPECT_EQ(dut.info()[InfoIndex(dut, "success")], 0.0);
  EXPECT_EQ(dut.simulator_faults(), 1);
  EXPECT_THROW(dut.Step({&action, 1}, &obs), Error) << "stepping a finished episode";
  dut.Reset(4, &obs);
  out = dut.Step({&action, 1}, &obs);
  EXPECT_FALSE(out.truncated);
  EXPECT_EQ(dut.info()[InfoIndex(dut, "success")], 1.0);
}

TEST(RingRoadEnvTest, LostVehicleTruncatesTheEpisode) {
  ExpectFaultTruncates([] { libsumo::Vehicle::remove("h5"); }, "vehicle_lost");
}

TEST(RingRoadEnvTest, CollisionTruncatesTheEpisode) {
  // put h4 onto h5: an overlap SUMO reports as a collision
  ExpectFaultTruncates(
      [] {
        libsumo::Vehicle::moveTo("h4", libsumo::Vehicle::getLaneID("h5"),
                                 libsumo::Vehicle::getLanePosition("h5") - 1.0);
      },
      "collision");
}

TEST(RingRoadEnvTest, BadOptionsAreRejectedByName) {
  EnvOptions options;
  options.params["warmup"] = 10;
  try {
    RingRoadEnv dut(options);
    FAIL() << "an unknown option was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("warmup"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("warmup_steps"), std::string::npos) << e.what();
  }
  options.params = {{"noise_std", -1.0}};
  EXPECT_THROW(RingRoadEnv{options}, Error);
}

TEST(RingRoadEnvTest, MissingNetconvertNamesThePackage) {
  const std::string saved_path = std::getenv("PATH") ? std::getenv("PATH") : "";
  ::setenv("PATH", "/nonexistent", 1);
  ::unsetenv("SUMO_HOME");
  try {
    RingRoadEnv dut;
    FAIL() << "built without netconvert";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("netconvert"), std::string::npos) << message;
    EXPECT_NE(message.find("'sumo'"), std::string::npos) << message;
  }
  ::setenv("PATH", saved_path.c_str(), 1);
}

}  // namespace
}  // namespace cher::envs::traffic
