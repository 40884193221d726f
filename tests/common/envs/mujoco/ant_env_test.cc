// Tests common/envs/mujoco/ant_env.cc: conformance and physical sanity of the ant tasks.
#include "common/envs/mujoco/ant_env.h"

#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "common/util/check.h"
#include "tests/common/envs/conformance.h"

namespace cher::envs {
namespace {

constexpr std::array<AntTask, 3> kTasks = {AntTask::kMaze, AntTask::kFourRooms, AntTask::kGather};

std::vector<double> Copy(std::span<const double> values) { return {values.begin(), values.end()}; }

// The ant at rest after standing 100 steps with zero action, moved to (x, y).
struct Pose {
  std::vector<double> qpos;
  std::vector<double> qvel;
};
Pose StandingPose(AntEnv& env, Observation* obs) {
  env.Reset(11, obs);
  const std::vector<double> zero(8, 0.0);
  for (int t = 0; t < 100; ++t) env.Step(zero, obs);
  return {Copy(env.qpos()), std::vector<double>(env.qvel().size(), 0.0)};
}

TEST(AntEnvTest, Conformance) {
  for (AntTask task : kTasks) {
    testing::RunConformance([task] { return std::make_unique<AntEnv>(task, EnvOptions{}); },
                            {.determinism_steps = 150, .random_steps = 1200});
  }
  EnvOptions contact;
  contact.params["contact_forces"] = 1.0;
  testing::RunConformance([contact] { return std::make_unique<AntEnv>(AntTask::kMaze, contact); },
                          {.determinism_steps = 100, .random_steps = 600});
}

TEST(AntEnvTest, WorkerObservationIsTheAntsOwnStateInEveryTask) {
  for (AntTask task : kTasks) {
    AntEnv dut(task, {});
    Observation obs = Observation::For(dut.spec());
    ASSERT_EQ(dut.spec().obs_dim, 30);
    dut.Reset(3, &obs);
    const std::vector<double> action(8, 5.0);
    for (int t = 1; t <= 3; ++t) dut.Step(action, &obs);
    for (int i = 0; i < 15; ++i) EXPECT_EQ(obs.worker[i], dut.qpos()[i]);
    for (int i = 0; i < 14; ++i) EXPECT_EQ(obs.worker[15 + i], dut.qvel()[i]);
    EXPECT_DOUBLE_EQ(obs.worker[29], 0.003);
    EXPECT_EQ(dut.spec().goal_dim(), 15);
    EXPECT_DOUBLE_EQ(dut.spec().goal_high[0], 10.0);
    EXPECT_DOUBLE_EQ(dut.spec().goal_high[2], 0.5);
    EXPECT_DOUBLE_EQ(dut.spec().goal_high[7], 0.5);  // hip
    EXPECT_DOUBLE_EQ(dut.spec().goal_high[8], 0.3);  // ankle
  }
}

TEST(AntEnvTest, ContactForcesAreAppendedAndClipped) {
  EnvOptions options;
  options.params["contact_forces"] = 1.0;
  AntEnv dut(AntTask::kGather, options);
  Observation obs = Observation::For(dut.spec());
  ASSERT_EQ(dut.spec().obs_dim, 30 + 6 * 13);
  dut.Reset(1, &obs);
  const std::vector<double> zero(8, 0.0);
  double largest = 0.0;
  for (int t = 0; t < 20; ++t) {
    dut.Step(zero, &obs);
    for (int i = 30; i < dut.spec().obs_dim; ++i)
      largest = std::max(largest, std::abs(obs.worker[i]));
  }
  // the feet carry the ant's weight, so some force saturates the ±1 clip
  EXPECT_DOUBLE_EQ(largest, 1.0);
}

TEST(AntEnvTest, StandsWithZeroAction) {
  for (AntTask task : kTasks) {
    AntEnv dut(task, {});
    Observation obs = Observation::For(dut.spec());
    dut.Reset(5, &obs);
    const std::vector<double> zero(8, 0.0);
    for (int t = 0; t < 100; ++t) {
      const StepOutcome out = dut.Step(zero, &obs);
      ASSERT_FALSE(out.done) << "fell at step " << t;
      ASSERT_GE(obs.worker[2], 0.3) << "step " << t;
      ASSERT_LE(obs.worker[2], 1.0) << "step " << t;
    }
    EXPECT_LT(std::hypot(obs.worker[0], obs.worker[1]), 0.5) << "drifted while standing";
  }
}

TEST(AntEnvTest, ScriptedGaitMovesIt) {
  AntEnv dut(AntTask::kGather, {});
  Observation obs = Observation::For(dut.spec());
  dut.Reset(2, &obs);
  std::vector<double> action(8);
  for (int t = 0; t < 100; ++t) {
    // each leg swings its hip and lifts its ankle a quarter period after its neighbour
    const double phase = 2.0 * std::numbers::pi * t / 10.0;
    for (int leg = 0; leg < 4; ++leg) {
      const double sign = leg % 2 == 0 ? 1.0 : -1.0;
      action[2 * leg] = 30.0 * std::sin(phase + leg * std::numbers::pi / 2);
      action[2 * leg + 1] = 30.0 * sign * std::cos(phase + leg * std::numbers::pi / 2);
    }
    dut.Step(action, &obs);
  }
  EXPECT_GT(std::hypot(obs.worker[0], obs.worker[1]), 1.0);
}

TEST(AntEnvTest, MazeWallStopsTheAnt) {
  // the wall row of the U-maze faces the start cell at y = 4; push the ant at it at 3 units/s
  AntEnv dut(AntTask::kMaze, {});
  Observation obs = Observation::For(dut.spec());
  Pose pose = StandingPose(dut, &obs);
  pose.qpos[0] = 0.0;
  pose.qpos[1] = 0.0;
  double y_max = 0.0;
  double z_max = 0.0;
  const std::vector<double> zero(8, 0.0);
  for (int t = 0; t < 60; ++t) {
    std::vector<double> qvel = Copy(dut.qvel());
    qvel[1] = 3.0;
    dut.SetStateForTest(t == 0 ? pose.qpos : Copy(dut.qpos()), qvel, &obs);
    dut.Step(zero, &obs);
    y_max = std::max(y_max, obs.worker[1]);
    z_max = std::max(z_max, obs.worker[2]);
  }
  // unobstructed it would pass y = 18. Pressed at 3 units/s every step, the soft contact lets the
  // torso (radius 0.25) sink a few centimetres into the face, never through it or over the top
  EXPECT_GT(y_max, 2.5) << "the ant never reached the wall";
  EXPECT_LT(y_max, 4.0 - 0.25 + 0.05);
  EXPECT_LT(z_max, 2.0);
}

TEST(AntEnvTest, MazeRewardAndSuccessAtTheRadius) {
  for (AntTask task : {AntTask::kMaze, AntTask::kFourRooms}) {
    AntEnv dut(task, {});
    Observation obs = Observation::For(dut.spec());
    Pose pose = StandingPose(dut, &obs);
    for (int i = 0; i < static_cast<int>(dut.spec().eval_targets.size()); ++i) {
      dut.SetEvalTarget(i);
      dut.Reset(7, &obs);
      const auto target = dut.target();
      EXPECT_EQ(target[0], dut.spec().eval_targets[i][0]);
      EXPECT_EQ(target[1], dut.spec().eval_targets[i][1]);
      EXPECT_EQ(obs.context[0], target[0]);
      EXPECT_EQ(obs.context[1], target[1]);
      // exactly 5 away succeeds, a hair further does not
      pose.qpos[0] = target[0];
      pose.qpos[1] = target[1] - 5.0;
      dut.SetStateForTest(pose.qpos, pose.qvel, &obs);
      EXPECT_EQ(dut.info()[0], 1.0);
      EXPECT_DOUBLE_EQ(dut.info()[1], 5.0);
      pose.qpos[1] = target[1] - 5.0 - 1e-9;
      dut.SetStateForTest(pose.qpos, pose.qvel, &obs);
      EXPECT_EQ(dut.info()[0], 0.0);
      // the reward is the negative distance after the step
      const StepOutcome out = dut.Step(std::vector<double>(8, 0.0), &obs);
      EXPECT_DOUBLE_EQ(out.reward,
                       -std::hypot(obs.worker[0] - target[0], obs.worker[1] - target[1]));
      EXPECT_FALSE(out.done);
    }
  }
}

TEST(AntEnvTest, MazeIgnoresTheAntsOwnTermination) {
  AntEnv dut(AntTask::kMaze, {});
  Observation obs = Observation::For(dut.spec());
  Pose pose = StandingPose(dut, &obs);
  pose.qpos[2] = 1.6;  // far above the ant's healthy range
  dut.SetStateForTest(pose.qpos, pose.qvel, &obs);
  EXPECT_FALSE(dut.Step(std::vector<double>(8, 0.0), &obs).done);
}

TEST(AntEnvTest, TrainingTargetsCoverTheirRange) {
  AntEnv dut(AntTask::kMaze, {});
  Observation obs = Observation::For(dut.spec());
  double lo = 1e9, hi = -1e9;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    dut.Reset(seed, &obs);
    for (double v : dut.target()) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  EXPECT_GE(lo, -4.0);
  EXPECT_LT(lo, -3.5);
  EXPECT_LE(hi, 20.0);
  EXPECT_GT(hi, 19.5);
  AntEnv rooms(AntTask::kFourRooms, {});
  std::set<std::pair<double, double>> corners;
  for (uint64_t seed = 0; seed < 50; ++seed) {
    rooms.Reset(seed, &obs);
    corners.insert({rooms.target()[0], rooms.target()[1]});
  }
  EXPECT_EQ(corners, (std::set<std::pair<double, double>>{{0, 20}, {20, 0}, {20, 20}}));
}

TEST(AntEnvTest, GatherCountsApplesAndBombsAlongAPath) {
  AntEnv dut(AntTask::kGather, {});
  Observation obs = Observation::For(dut.spec());
  Pose pose = StandingPose(dut, &obs);
  dut.Reset(3, &obs);
  // two apples and a bomb on the line y = 0, an apple and a bomb off it
  dut.SetObjectsForTest({{2, 0, true, false},
                         {4, 0, true, false},
                         {6, 0, false, false},
                         {0, 6, true, false},
                         {-6, 0, false, false}});
  double total = 0.0;
  for (double x = 0.5; x <= 6.0; x += 0.5) {  // the arena's wall stands at x = 7
    pose.qpos[0] = x;
    pose.qpos[1] = 0.0;
    dut.SetStateForTest(pose.qpos, pose.qvel, &obs);
    const StepOutcome out = dut.Step(std::vector<double>(8, 0.0), &obs);
    ASSERT_FALSE(out.done);
    total += out.reward;
  }
  EXPECT_DOUBLE_EQ(total, 2.0 - 1.0);
  EXPECT_EQ(dut.info()[1], 2.0);  // apples
  EXPECT_EQ(dut.info()[2], 1.0);  // bombs
  EXPECT_EQ(dut.info()[0], 1.0);  // a positive net catch
  // collected objects give nothing a second time
  pose.qpos[0] = 2.0;
  dut.SetStateForTest(pose.qpos, pose.qvel, &obs);
  EXPECT_EQ(dut.Step(std::vector<double>(8, 0.0), &obs).reward, 0.0);
}

TEST(AntEnvTest, GatherCatchRangeIsOne) {
  AntEnv dut(AntTask::kGather, {});
  Observation obs = Observation::For(dut.spec());
  Pose pose = StandingPose(dut, &obs);
  pose.qpos[0] = 0.0;
  pose.qpos[1] = 0.0;
  dut.SetStateForTest(pose.qpos, pose.qvel, &obs);
  dut.Step(std::vector<double>(8, 0.0), &obs);
  const double x = obs.worker[0], y = obs.worker[1];
  // an apple 1.02 away is missed, one 0.98 away is caught (the ant moves a little in one step)
  dut.SetObjectsForTest({{x + 1.02, y, true, false}});
  dut.SetStateForTest(Copy(dut.qpos()), pose.qvel, &obs);
  EXPECT_EQ(dut.Step(std::vector<double>(8, 0.0), &obs).reward, 0.0);
  dut.SetObjectsForTest({{obs.worker[0] + 0.98, obs.worker[1], true, false}});
  dut.SetStateForTest(Copy(dut.qpos()), pose.qvel, &obs);
  EXPECT_EQ(dut.Step(std::vector<double>(8, 0.0), &obs).reward, 1.0);
}

TEST(AntEnvTest, GatherEndsWhenEveryObjectIsCaught) {
  // rllab's GatherEnv: no object left ends the episode (done, the catch's reward kept)
  AntEnv dut(AntTask::kGather, {});
  Observation obs = Observation::For(dut.spec());
  Pose pose = StandingPose(dut, &obs);
  dut.Reset(5, &obs);
  dut.SetObjectsForTest({{2, 0, true, false}, {4, 0, false, false}});
  pose.qpos[1] = 0.0;
  pose.qpos[0] = 2.0;
  dut.SetStateForTest(pose.qpos, pose.qvel, &obs);
  const StepOutcome first = dut.Step(std::vector<double>(8, 0.0), &obs);
  EXPECT_EQ(first.reward, 1.0);
  EXPECT_FALSE(first.done) << "a bomb is left";
  pose.qpos[0] = 4.0;
  dut.SetStateForTest(pose.qpos, pose.qvel, &obs);
  const StepOutcome last = dut.Step(std::vector<double>(8, 0.0), &obs);
  EXPECT_EQ(last.reward, -1.0);
  EXPECT_TRUE(last.done);
  EXPECT_FALSE(last.truncated);
  EXPECT_EQ(dut.info()[3], 0.0);  // ended by the catch, not a fall
}

TEST(AntEnvTest, GatherObjectsAreFreshEvenCoordinatesAtEachReset) {
  AntEnv dut(AntTask::kGather, {});
  Observation obs = Observation::For(dut.spec());
  dut.Reset(1, &obs);
  const auto first = dut.objects();
  dut.Reset(2, &obs);
  const auto second = dut.objects();
  ASSERT_EQ(first.size(), 16u);
  int apples = 0;
  bool moved = false;
  for (size_t i = 0; i < first.size(); ++i) {
    const auto& o = first[i];
    apples += o.apple;
    EXPECT_FALSE(o.collected);
    EXPECT_EQ(std::fmod(o.x, 2.0), 0.0);
    EXPECT_EQ(std::fmod(o.y, 2.0), 0.0);
    // rllab's randint(−3, 3)·2: {−6, …, 4}, nothing within 2 of the start
    EXPECT_GE(o.x, -6.0);
    EXPECT_LE(o.x, 4.0);
    EXPECT_GE(o.y, -6.0);
    EXPECT_LE(o.y, 4.0);
    EXPECT_GE(o.x * o.x + o.y * o.y, 4.0);
    for (size_t j = 0; j < i; ++j) EXPECT_FALSE(o.x == first[j].x && o.y == first[j].y);
    moved |= o.x != second[i].x || o.y != second[i].y;
  }
  EXPECT_EQ(apples, 8);
  EXPECT_TRUE(moved);
}

TEST(AntEnvTest, GatherSensorsSeeObjectsByBearingAndDistance) {
  AntEnv dut(AntTask::kGather, {});
  Observation obs = Observation::For(dut.spec());
  Pose pose = StandingPose(dut, &obs);
  // torso at the origin facing +x (identity quaternion)
  pose.qpos[0] = 0.0;
  pose.qpos[1] = 0.0;
  pose.qpos[3] = 1.0;
  pose.qpos[4] = pose.qpos[5] = pose.qpos[6] = 0.0;
  dut.SetObjectsForTest({{3, 0, true, false},     // straight ahead, half range: bin 5
                         {0, -3, false, false},   // to the right, −90°: bin 2
                         {-8, 0, true, false}});  // beyond range
  dut.SetStateForTest(pose.qpos, pose.qvel, &obs);
  std::vector<double> expected(20, 0.0);
  expected[5] = 0.5;
  expected[10 + 2] = 0.5;
  for (int i = 0; i < 20; ++i) EXPECT_NEAR(obs.context[i], expected[i], 1e-12) << "bin " << i;
  // turned 90° left, the apple ahead is now to the right (bin 2)
  pose.qpos[3] = std::cos(std::numbers::pi / 4);
  pose.qpos[6] = std::sin(std::numbers::pi / 4);
  dut.SetStateForTest(pose.qpos, pose.qvel, &obs);
  EXPECT_NEAR(obs.context[2], 0.5, 1e-12);
}

TEST(AntEnvTest, GatherFallEndsTheEpisodeWithoutReward) {
  AntEnv dut(AntTask::kGather, {});
  Observation obs = Observation::For(dut.spec());
  Pose pose = StandingPose(dut, &obs);
  pose.qpos[0] = 0.0;
  pose.qpos[1] = 0.0;
  pose.qpos[2] = 1.6;  // above the range [0.3, 1.0], over an apple
  dut.SetObjectsForTest({{0, 0, true, false}});
  dut.SetStateForTest(pose.qpos, pose.qvel, &obs);
  EXPECT_EQ(dut.info()[3], 0.0);  // "fell"
  const StepOutcome out = dut.Step(std::vector<double>(8, 0.0), &obs);
  EXPECT_TRUE(out.done);
  EXPECT_FALSE(out.truncated);
  EXPECT_EQ(out.reward, 0.0);
  EXPECT_EQ(dut.info()[3], 1.0);  // the episode's falls, for evaluation (eval_extras)
  // upside down on the floor the torso sits below 0.3
  pose.qpos[2] = 0.3;
  pose.qpos[3] = 0.0;
  pose.qpos[4] = 1.0;
  dut.Reset(4, &obs);
  dut.SetStateForTest(pose.qpos, pose.qvel, &obs);
  bool fell = false;
  for (int t = 0; t < 20 && !fell; ++t) fell = dut.Step(std::vector<double>(8, 0.0), &obs).done;
  EXPECT_TRUE(fell);
}

TEST(AntEnvTest, SimulatorFaultTruncatesAndIsCounted) {
  AntEnv dut(AntTask::kMaze, {});
  Observation obs = Observation::For(dut.spec());
  // a training episode whose target lies within 5 of the start (where the reset puts the ant)
  uint64_t seed = 0;
  do {
    dut.Reset(++seed, &obs);
  } while (std::hypot(dut.target()[0], dut.target()[1]) > 4.0);
  std::vector<double> qvel = Copy(dut.qvel());
  qvel[6] = 1e11;  // beyond MuJoCo's limit: it resets itself in the next step
  dut.SetStateForTest(Copy(dut.qpos()), qvel, &obs);
  const StepOutcome out = dut.Step(std::vector<double>(8, 0.0), &obs);
  EXPECT_TRUE(out.truncated);
  EXPECT_FALSE(out.done);
  EXPECT_EQ(out.truncation_reason, "simulator_reset");
  EXPECT_EQ(dut.simulator_faults(), 1);
  EXPECT_EQ(dut.info()[0], 0.0) << "a faulted episode is no success";
  for (double v : obs.worker) EXPECT_TRUE(std::isfinite(v));
  dut.Reset(2, &obs);
  EXPECT_FALSE(dut.Step(std::vector<double>(8, 0.0), &obs).truncated);
  EXPECT_EQ(dut.simulator_faults(), 1);
}

TEST(AntEnvTest, BadActionsAreErrorsNamingTheProblem) {
  AntEnv dut(AntTask::kMaze, {});
  Observation obs = Observation::For(dut.spec());
  dut.Reset(1, &obs);
  try {
    dut.Step(std::vector<double>(7, 0.0), &obs);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("action has 7 values, expected 8"), std::string::npos);
  }
  std::vector<double> action(8, 0.0);
  action[3] = std::numeric_limits<double>::infinity();
  try {
    dut.Step(action, &obs);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("action[3] is inf"), std::string::npos) << e.what();
  }
  action[3] = 45.0;
  dut.Step(action, &obs);
  dut.Step(action, &obs);
  EXPECT_EQ(dut.clipped_actions(), 2);
}

}  // namespace
}  // namespace cher::envs
