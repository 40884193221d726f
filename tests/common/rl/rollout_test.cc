// Tests common/rl/rollout.cc's training loop and whole evaluations on the point task.
#include "common/rl/rollout.h"

#include <gtest/gtest.h>

#include "common/rl/learner_core.h"
#include "support/point_task.h"

namespace cher::rl {
namespace {

// The point task, counting its resets.
class CountingPointTask final : public envs::Environment {
 public:
  const envs::EnvSpec& spec() const override { return task_.spec(); }
  void Reset(uint64_t seed, envs::Observation* obs) override {
    ++resets;
    task_.Reset(seed, obs);
  }
  envs::StepOutcome Step(std::span<const double> action, envs::Observation* obs) override {
    return task_.Step(action, obs);
  }
  std::span<const double> info() const override { return task_.info(); }
  void SetEvalTarget(int index) override { task_.SetEvalTarget(index); }
  int64_t clipped_actions() const override { return task_.clipped_actions(); }
  int64_t simulator_faults() const override { return task_.simulator_faults(); }

  int resets = 0;

 private:
  support::PointTask task_;
};

RlConfig CherConfig() {
  RlConfig config;
  config.algo = Algo::kCher;
  return config;
}

// A point task, CHER's acting policy at its initial weights, and chunks of 20 steps.
struct Fixture {
  CountingPointTask env;
  RlConfig config = CherConfig();
  TaskSpec task = TaskFromSpec(env.spec(), Algo::kCher);
  ActingPolicy policy{config, task, ExplorationConfig{}};
  ChunkBuilder builder;

  Fixture() : builder(Header(), env.spec().info_names, 20) {}
  TransitionChunk Header() const {
    TransitionChunk header;
    header.run_id = "rollout-test";
    header.actor_incarnation = 1;
    header.obs_dim = task.shape.obs_dim;
    header.context_dim = task.shape.context_dim;
    header.goal_dim = task.shape.goal_dim;
    header.action_dim = task.shape.action_dim;
    return header;
  }
};

TEST(TrainingRolloutTest, ChunksAndEpisodesComeOutWhereTheirSizesSay) {
  Fixture f;
  TrainingRollout dut(&f.env, &f.policy, &f.builder);
  Rng rng(3);
  int chunks = 0, ended = 0;
  for (int step = 1; step <= 120; ++step) {
    const TrainingStep s = dut.Step(ActMode::kRandom, rng);
    // reset at the first step and at the step after each episode's end, never right at the end:
    // the environment still shows the step that ended the episode
    EXPECT_EQ(f.env.resets, 1 + (step - 1) / 50) << step;
    // 20 steps a chunk, 50 a point-task episode (truncated at its horizon)
    EXPECT_EQ(s.chunk_full, step % 20 == 0) << step;
    EXPECT_EQ(s.episode_ended, step % 50 == 0) << step;
    EXPECT_EQ(s.episode_index, (step - 1) / 50) << step;
    if (s.chunk_full) {
      ++chunks;
      EXPECT_EQ(f.builder.chunk().num_steps, 20);
      EXPECT_EQ(f.builder.chunk().episode_index[0], (step - 20) / 50);
      f.builder.Clear();
    }
    if (s.episode_ended) {
      ++ended;
      EXPECT_EQ(s.episode.length, 50);
      EXPECT_TRUE(s.episode.truncated);
      EXPECT_EQ(s.truncation_reason, "horizon");
      EXPECT_LT(s.episode.ret, 0.0);  // the reward is minus a distance
    }
  }
  EXPECT_EQ(chunks, 6);
  EXPECT_EQ(ended, 2);
  EXPECT_EQ(dut.episodes(), 2);
  EXPECT_EQ(f.builder.actor_steps(), 120);
}

TEST(TrainingRolloutTest, TheSameSeedActsTheSameSteps) {
  Fixture a, b;
  TrainingRollout first(&a.env, &a.policy, &a.builder), second(&b.env, &b.policy, &b.builder);
  Rng rng_a(9), rng_b(9);
  for (int step = 0; step < 20; ++step) {
    first.Step(ActMode::kNoisy, rng_a);
    second.Step(ActMode::kNoisy, rng_b);
  }
  EXPECT_EQ(a.builder.chunk().action, b.builder.chunk().action);
  EXPECT_EQ(a.builder.chunk().obs, b.builder.chunk().obs);
}

TEST(EvaluateTest, EveryTargetGetsItsEpisodesAndTheTrainingDistributionComesBack) {
  Fixture f;
  const int targets = static_cast<int>(f.env.spec().eval_targets.size());
  ASSERT_GT(targets, 1);
  std::vector<int> seen;
  Rng rng(4);
  const EvaluationResult result =
      Evaluate(&f.env, &f.policy, 3, rng, [&](int target, const RolloutEpisode& episode) {
        seen.push_back(target);
        EXPECT_EQ(episode.length, 50);
      });
  EXPECT_EQ(result.episodes, 3 * targets);
  ASSERT_EQ(static_cast<int>(seen.size()), 3 * targets);
  for (int i = 0; i < 3 * targets; ++i) EXPECT_EQ(seen[i], i / 3);
  EXPECT_GE(result.success_rate, 0.0);
  EXPECT_LE(result.success_rate, 1.0);
  EXPECT_LT(result.average_return, 0.0);
}

}  // namespace
}  // namespace cher::rl
