// Tests the worker's bootstrap at an environment termination (common/rl/replay.cc) on a real
// Ant Gather fall: h-baselines never cuts the goal-conditioned worker's bootstrap there, since its
// rewards are negative distances and a cut would make falling its cheapest way out of a goal; the
// manager's period and a flat agent's step do end there.
#include <vector>

#include <gtest/gtest.h>

#include "common/envs/mujoco/ant_env.h"
#include "common/rl/learner_core.h"
#include "common/rl/replay.h"
#include "common/util/rng.h"
#include "tests/common/rl/test_chunks.h"

namespace cher::rl {
namespace {

// One Ant Gather episode under random goals and actions, lifted over the fall range at step 24 so
// that the environment ends it at step 25; returned as one chunk.
TransitionChunk GatherEpisodeEndingInAFall(Algo algo) {
  envs::AntEnv env(envs::AntTask::kGather, {});
  testing::ChunkOptions options;
  options.seed = 3;
  options.chunk_ends_with_episode = true;
  options.before_step = [&env](int step, envs::Observation* obs) {
    if (step != 24) return;
    std::vector<double> qpos(env.qpos().begin(), env.qpos().end());
    qpos[2] = 1.6;  // above the Gather's fall range [0.3, 1.0]
    env.SetStateForTest(qpos, std::vector<double>(env.qvel().size(), 0.0), obs);
  };
  const std::vector<TransitionChunk> chunks = testing::RandomChunks(env, algo, 1, 1000, options);
  const TransitionChunk& chunk = chunks.front();
  EXPECT_EQ(chunk.num_steps, 25) << "the lifted ant did not end the episode at step 25";
  EXPECT_TRUE(chunk.done.back());
  EXPECT_FALSE(chunk.truncated.back());
  return chunk;
}

// not_done of every sampled worker step whose next state is the fall (torso above 1.0), and
// whether any was sampled.
std::vector<float> NotDoneAtTheFall(const HierarchicalReplay& replay, const TaskShape& shape) {
  Rng rng(5);
  WorkerBatch b;
  std::vector<float> at_fall;
  for (int draw = 0; draw < 20; ++draw) {
    replay.SampleWorker(64, rng, &b);
    for (int j = 0; j < 64; ++j) {
      if (b.next_state(2, j) > 1.0f) at_fall.push_back(b.not_done(0, j));
    }
  }
  EXPECT_FALSE(at_fall.empty()) << "no sample of the fall step (obs " << shape.obs_dim << ")";
  return at_fall;
}

TEST(TerminalTest, TheGoalConditionedWorkerBootstrapsAtAFallAndTheManagerDoesNot) {
  const TransitionChunk chunk = GatherEpisodeEndingInAFall(Algo::kCher);
  envs::AntEnv env(envs::AntTask::kGather, {});
  const TaskSpec task = TaskFromSpec(env.spec(), Algo::kCher);
  for (const bool bootstraps : {true, false}) {
    HierarchicalReplay replay(task.shape, task.goals, 10, 1000, 10.0, bootstraps);
    ASSERT_EQ(replay.Ingest(chunk), IngestStatus::kAccepted);
    ASSERT_EQ(replay.size_transitions(), 25);
    for (float not_done : NotDoneAtTheFall(replay, task.shape)) {
      EXPECT_EQ(not_done, bootstraps ? 1.f : 0.f) << "bootstraps " << bootstraps;
    }
    // the manager's last period (steps 20–24) ends at the fall, its bootstrap cut either way
    Rng rng(6);
    ManagerBatch m;
    int last_periods = 0;
    for (int draw = 0; draw < 10; ++draw) {
      replay.SampleManager(32, rng, &m);
      for (int j = 0; j < 32; ++j) {
        if (m.next_state(2, j) > 1.0f) {
          ++last_periods;
          EXPECT_EQ(m.not_done(0, j), 0.f);
        } else {
          EXPECT_EQ(m.not_done(0, j), 1.f);
        }
      }
    }
    EXPECT_GT(last_periods, 0);
  }
}

TEST(TerminalTest, AFlatAgentStopsAtAFall) {
  const TransitionChunk chunk = GatherEpisodeEndingInAFall(Algo::kTd3);
  envs::AntEnv env(envs::AntTask::kGather, {});
  const TaskSpec task = TaskFromSpec(env.spec(), Algo::kTd3);
  HierarchicalReplay replay(task.shape, task.goals, 10, 1000, 10.0, /*bootstraps=*/true);
  ASSERT_EQ(replay.Ingest(chunk), IngestStatus::kAccepted);
  for (float not_done : NotDoneAtTheFall(replay, task.shape)) EXPECT_EQ(not_done, 0.f);
}

}  // namespace
}  // namespace cher::rl
