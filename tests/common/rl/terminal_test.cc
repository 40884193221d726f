// Tests the worker's bootstrap at an environment termination (common/rl/replay.cc) on a real
// Ant Gather fall: h-baselines never cuts the goal-conditioned worker's bootstrap there, since its
// rewards are negative distances and a cut would make falling its cheapest way out of a goal; the
// manager's period and a flat agent's step do end there. And h-baselines' sampler never draws the
// fall (a period's last step) for the worker at all.
#include <functional>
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

// not_done of every sampled worker step whose next state is the fall (torso above 1.0).
std::vector<float> NotDoneAtTheFall(const HierarchicalReplay& replay) {
  Rng rng(5);
  WorkerBatch b;
  std::vector<float> at_fall;
  for (int draw = 0; draw < 20; ++draw) {
    replay.SampleWorker(64, rng, &b);
    for (int j = 0; j < 64; ++j) {
      if (b.next_state(2, j) > 1.0f) at_fall.push_back(b.not_done(0, j));
    }
  }
  return at_fall;
}

// A replay for `algo` holding one Ant Gather episode that ends in a fall at its 25th step.
HierarchicalReplay ReplayWithAFall(Algo algo, WorkerSampling sampling) {
  const TransitionChunk chunk = GatherEpisodeEndingInAFall(algo);
  envs::AntEnv env(envs::AntTask::kGather, {});
  const TaskSpec task = TaskFromSpec(env.spec(), algo);
  HierarchicalReplay replay(task.shape, task.goals, 10, 1000, 10.0, sampling);
  EXPECT_EQ(replay.Ingest(chunk), IngestStatus::kAccepted);
  EXPECT_EQ(replay.size_transitions(), 25);
  return replay;
}

// Calls `visit` on each column of 10 manager batches of 32; returns how many columns were the
// period that ends at the fall (torso above 1.0 after it).
int VisitManagerSamples(const HierarchicalReplay& replay,
                        const std::function<void(const ManagerBatch&, int, bool)>& visit) {
  Rng rng(6);
  ManagerBatch m;
  int fallen_periods = 0;
  for (int draw = 0; draw < 10; ++draw) {
    replay.SampleManager(32, rng, &m);
    for (int j = 0; j < 32; ++j) {
      const bool fallen = m.next_state(2, j) > 1.0f;
      fallen_periods += fallen;
      visit(m, j, fallen);
    }
  }
  return fallen_periods;
}

TEST(TerminalTest, TheGoalConditionedWorkerBootstrapsAtAFallAndTheManagerDoesNot) {
  for (const bool bootstraps : {true, false}) {
    const HierarchicalReplay replay = ReplayWithAFall(
        Algo::kCher, {.bootstraps_at_termination = bootstraps, .samples_period_end = true});
    const std::vector<float> at_fall = NotDoneAtTheFall(replay);
    EXPECT_FALSE(at_fall.empty()) << "no sample of the fall step";
    for (float not_done : at_fall) {
      EXPECT_EQ(not_done, bootstraps ? 1.f : 0.f) << "bootstraps " << bootstraps;
    }
    // the manager's last period (steps 20–24) ends at the fall, its bootstrap cut either way
    const int fallen = VisitManagerSamples(replay, [](const ManagerBatch& m, int j, bool fall) {
      EXPECT_EQ(m.not_done(0, j), fall ? 0.f : 1.f);
    });
    EXPECT_GT(fallen, 0);
  }
}

TEST(TerminalTest, AFlatAgentStopsAtAFall) {
  // a flat agent draws every step, whatever the hierarchy's sampling says
  const HierarchicalReplay replay = ReplayWithAFall(Algo::kTd3, {});
  const std::vector<float> at_fall = NotDoneAtTheFall(replay);
  EXPECT_FALSE(at_fall.empty()) << "no sample of the fall step";
  for (float not_done : at_fall) EXPECT_EQ(not_done, 0.f);
}

TEST(TerminalTest, TheAuthorsSamplerNeverGivesTheWorkerOrTheCooperativeGradientTheFall) {
  const HierarchicalReplay replay = ReplayWithAFall(Algo::kCher, {});
  EXPECT_TRUE(NotDoneAtTheFall(replay).empty()) << "the worker drew the transition into the fall";
  // the manager's batches still hold the fallen period, but their worker step is never the fall
  const int fallen = VisitManagerSamples(replay, [](const ManagerBatch& m, int j, bool) {
    EXPECT_LE(m.worker_next_obs(2, j), 1.0f) << "the cooperative gradient's step is the fall";
  });
  EXPECT_GT(fallen, 0);
}

}  // namespace
}  // namespace cher::rl
