// Tests the worker's bootstrap at an environment termination (common/rl/replay.cc) on a real
// Ant Gather fall: h-baselines never cuts the goal-conditioned worker's bootstrap there, since its
// rewards are negative distances and a cut would make falling its cheapest way out of a goal; the
// manager's period and a flat agent's step do end there.
#include <vector>

#include <gtest/gtest.h>

#include "common/envs/mujoco/ant_env.h"
#include "common/rl/chunk_builder.h"
#include "common/rl/learner_core.h"
#include "common/rl/policy.h"
#include "common/rl/replay.h"
#include "common/util/rng.h"

namespace cher::rl {
namespace {

// One Ant Gather episode under random goals and actions, lifted over the fall range at step 24 so
// that the environment ends it at step 25; returned as one chunk.
TransitionChunk GatherEpisodeEndingInAFall(Algo algo) {
  envs::AntEnv env(envs::AntTask::kGather, {});
  RlConfig config;
  config.algo = algo;
  const TaskSpec task = TaskFromSpec(env.spec(), algo);
  ActingPolicy policy(config, task, ExplorationConfig{});
  TransitionChunk header;
  header.run_id = "test";
  header.env_name = env.spec().name;
  header.obs_dim = task.shape.obs_dim;
  header.context_dim = task.shape.context_dim;
  header.goal_dim = task.shape.goal_dim;
  header.action_dim = task.shape.action_dim;
  ChunkBuilder builder(header, env.spec().info_names, 1000);
  Rng rng(3);
  envs::Observation obs = envs::Observation::For(env.spec());
  envs::Observation next = envs::Observation::For(env.spec());
  env.Reset(7, &obs);
  policy.BeginEpisode();
  for (int t = 0;; ++t) {
    if (t == 24) {
      std::vector<double> qpos(env.qpos().begin(), env.qpos().end());
      qpos[2] = 1.6;  // above the Gather's fall range [0.3, 1.0]
      env.SetStateForTest(qpos, std::vector<double>(env.qvel().size(), 0.0), &obs);
    }
    const std::vector<float> o(obs.worker.begin(), obs.worker.end());
    const std::vector<float> c(obs.context.begin(), obs.context.end());
    std::vector<float> a(task.shape.action_dim);
    const bool start = policy.Act(o.data(), c.data(), ActMode::kRandom, rng, a.data());
    const envs::StepOutcome out = env.Step(std::vector<double>(a.begin(), a.end()), &next);
    const std::vector<float> n(next.worker.begin(), next.worker.end());
    const std::vector<float> nc(next.context.begin(), next.context.end());
    StepRecord r;
    r.obs = o.data();
    r.next_obs = n.data();
    r.context = c.data();
    r.next_context = nc.data();
    r.goal = policy.goal().data();
    r.action = a.data();
    r.reward = static_cast<float>(out.reward);
    r.episode_step = t;
    r.period_start = start;
    r.done = out.done;
    r.truncated = out.truncated;
    r.info = env.info().data();
    builder.Add(r);
    policy.Advance(o.data(), n.data());
    EXPECT_FALSE(out.truncated);
    if (out.done) {
      EXPECT_EQ(t, 24) << "the ant fell at another step";
      return builder.chunk();
    }
    std::swap(obs, next);
    if (t > 40) break;
  }
  ADD_FAILURE() << "the lifted ant did not end the episode";
  return builder.chunk();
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
