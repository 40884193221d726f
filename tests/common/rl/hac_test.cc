// Tests common/rl/hac.cc (hindsight action and penalty transitions), the worker's hindsight goals
// (HierarchicalReplay::SampleWorkerHindsight), subgoal testing at acting time (common/rl/policy.cc)
// and the penalty transitions the learner builds from the chunk's subgoal_tested marks.
#include "common/rl/hac.h"

#include <cmath>
#include <sstream>

#include <gtest/gtest.h>

#include "common/rl/learner_core.h"
#include "common/rl/policy.h"
#include "support/point_task.h"

namespace cher::rl {
using support::PointTask;
namespace {

const GoalSpace kGoals({0, 1}, {-1.f, -1.f}, {1.f, 1.f}, envs::GoalMode::kRelative);

TEST(HacTest, HindsightActionsAndOnePenaltyPerMissedTest) {
  // three periods (obs_dim 2, no context): a missed test, a reached test, a missed non-test
  ManagerBatch in;
  in.state.resize(2, 3);
  in.next_state.resize(2, 3);
  in.goal.resize(2, 3);
  in.reward.resize(1, 3);
  in.not_done.resize(1, 3);
  in.state << 0.f, 0.2f, 0.5f, 0.f, -0.1f, 0.5f;
  in.goal << 0.5f, 0.1f, -0.4f, 0.f, 0.f, 0.3f;
  in.next_state << 0.1f, 0.35f, 0.5f, 0.f, -0.1f, 0.5f;
  in.reward << -3.f, -2.f, -1.f;
  in.not_done << 1.f, 1.f, 0.f;
  in.tested = {1, 1, 0};
  ManagerBatch out;
  const int penalties = BuildHacManagerBatch(in, kGoals, 0.9, 0.1, &out);
  // period 0: carried goal 0 + 0.5 − 0.1 = 0.4 > 0.1, missed; period 1: 0.2 + 0.1 − 0.35 = −0.05
  EXPECT_EQ(penalties, 1);
  ASSERT_EQ(out.goal.cols(), 4);
  for (int j = 0; j < 3; ++j) {
    EXPECT_EQ(out.goal(0, j), in.next_state(0, j) - in.state(0, j)) << j;  // achieved s_{t+k} − s_t
    EXPECT_EQ(out.goal(1, j), in.next_state(1, j) - in.state(1, j)) << j;
    EXPECT_EQ(out.reward(0, j), in.reward(0, j));
    EXPECT_EQ(out.not_done(0, j), in.not_done(0, j));
    EXPECT_TRUE(out.state.col(j) == in.state.col(j));
    EXPECT_TRUE(out.next_state.col(j) == in.next_state.col(j));
  }
  // the penalty: period 0's state and original goal, its reward −3 forever (−3 / (1 − 0.9)), no
  // bootstrap
  EXPECT_TRUE(out.state.col(3) == in.state.col(0));
  EXPECT_TRUE(out.next_state.col(3) == in.next_state.col(0));
  EXPECT_TRUE(out.goal.col(3) == in.goal.col(0));
  EXPECT_NEAR(out.reward(0, 3), -30.f, 1e-4f);
  EXPECT_EQ(out.not_done(0, 3), 0.f);
}

TEST(HacTest, AMissedTestIsWorthNoMoreThanPayingItsPeriodForever) {
  // point-maze's scale: a period costs ≈ −35 (−distance summed over k = 10 steps), so a penalty
  // of −k would beat every bootstrapped value and make missed goals the manager's best action
  const double gamma = 0.99;
  for (const float r : {-35.f, -10.f, -0.5f}) {
    ManagerBatch in;
    in.state = nn::Matrix::Zero(2, 1);
    in.next_state = nn::Matrix::Zero(2, 1);
    in.goal = nn::Matrix::Constant(2, 1, 0.8f);  // asked 0.8 each way, moved nowhere: missed
    in.reward = nn::Matrix::Constant(1, 1, r);
    in.not_done = nn::Matrix::Ones(1, 1);
    in.tested = {1};
    ManagerBatch out;
    ASSERT_EQ(BuildHacManagerBatch(in, kGoals, gamma, 0.1, &out), 1);
    const float penalty = out.reward(0, 1);
    EXPECT_EQ(out.not_done(0, 1), 0.f);
    // the penalty is the lowest value paying r every period can reach: no transition of reward r
    // whose next state is worth at least the penalty is worth less
    EXPECT_LE(penalty, r + gamma * penalty + 1e-4 * std::abs(penalty)) << "period reward " << r;
    EXPECT_NEAR(penalty, r / (1.0 - gamma), 1e-3 * std::abs(r / (1.0 - gamma)));
  }
  // rewards at or above 0: nothing is lower than a zero forever
  EXPECT_EQ(HacPenalty(2.f, gamma), 0.f);
}

// A chunk of one actor, `periods` periods of k steps moving by `velocity` per step from `start`,
// goals set at each period start to `goal` and carried by h.
TransitionChunk StraightPeriods(int periods, int k, const float start[2], const float velocity[2],
                                const float goal[2], bool tested, int64_t seq) {
  TransitionChunk c;
  c.run_id = "test";
  c.seq = seq;
  c.obs_dim = 2;
  c.context_dim = 2;
  c.goal_dim = 2;
  c.action_dim = 2;
  c.Resize(periods * k, 0);
  float s[2] = {start[0], start[1]};
  for (int p = 0; p < periods; ++p) {
    float g[2] = {goal[0], goal[1]};
    for (int i = 0; i < k; ++i) {
      const int t = p * k + i;
      const float next[2] = {s[0] + velocity[0], s[1] + velocity[1]};
      for (int d = 0; d < 2; ++d) {
        c.obs[t * 2 + d] = s[d];
        c.next_obs[t * 2 + d] = next[d];
        c.goal[t * 2 + d] = g[d];
        c.action[t * 2 + d] = velocity[d] * 10.f;
      }
      c.reward[t] = -1.f;
      c.period_start[t] = i == 0;
      c.subgoal_tested[t] = tested;
      kGoals.Transition(s, g, next, g);
      std::copy_n(next, 2, s);
    }
  }
  return c;
}

TEST(HacTest, WorkerHindsightGoalsAreRecomputedThroughH) {
  HierarchicalReplay dut(TaskShape{2, 2, 2, 2}, kGoals, 4, 400, 1.0);
  const float start[2] = {0.1f, -0.2f}, velocity[2] = {0.03f, 0.01f}, goal[2] = {0.5f, 0.5f};
  ASSERT_EQ(dut.Ingest(StraightPeriods(1, 4, start, velocity, goal, false, 0)),
            IngestStatus::kAccepted);
  Rng rng(4);
  WorkerBatch b;
  dut.SampleWorkerHindsight(64, 1.0, rng, &b);
  const float end[2] = {start[0] + 4 * velocity[0], start[1] + 4 * velocity[1]};
  for (int j = 0; j < 64; ++j) {
    const float* s = b.state.col(j).data();
    const float* next = b.next_state.col(j).data();
    for (int d = 0; d < 2; ++d) {
      EXPECT_NEAR(s[2 + d], end[d] - s[d], 1e-6f);        // s_{t+k} − s_{t+i}
      EXPECT_NEAR(next[2 + d], end[d] - next[d], 1e-6f);  // h carries it to the next step
    }
    const float dx = end[0] - next[0], dy = end[1] - next[1];
    EXPECT_NEAR(b.reward(0, j), -std::sqrt(dx * dx + dy * dy + GoalSpace::kEpsilon), 1e-6f);
  }
  // fraction 0: the stored goals and rewards
  dut.SampleWorkerHindsight(64, 0.0, rng, &b);
  for (int j = 0; j < 64; ++j) {
    const float* s = b.state.col(j).data();
    const int i = static_cast<int>(std::lround((s[0] - start[0]) / velocity[0]));
    EXPECT_NEAR(s[2], goal[0] - i * velocity[0], 1e-5f);
    EXPECT_NEAR(b.reward(0, j), kGoals.IntrinsicReward(s, s + 2, b.next_state.col(j).data()),
                1e-6f);
  }
}

TEST(HacTest, TestMarksSurviveACheckpoint) {
  HierarchicalReplay source(TaskShape{2, 2, 2, 2}, kGoals, 4, 400, 1.0);
  const float start[2] = {0.f, 0.f}, velocity[2] = {0.01f, 0.f}, goal[2] = {0.5f, 0.f};
  TransitionChunk tested = StraightPeriods(1, 4, start, velocity, goal, true, 0);
  TransitionChunk untested = StraightPeriods(1, 4, velocity, velocity, goal, false, 1);
  ASSERT_EQ(source.Ingest(tested), IngestStatus::kAccepted);
  ASSERT_EQ(source.Ingest(untested), IngestStatus::kAccepted);
  std::stringstream bytes;
  BinaryWriter out(&bytes);
  source.Save(out);
  HierarchicalReplay dut(TaskShape{2, 2, 2, 2}, kGoals, 4, 400, 1.0);
  BinaryReader in(&bytes);
  dut.Load(in);
  Rng rng(1);
  ManagerBatch b;
  dut.SampleManager(64, rng, &b);
  int marked = 0;
  for (int j = 0; j < 64; ++j) {
    EXPECT_EQ(b.tested[j] != 0, b.state(0, j) == start[0]) << j;
    marked += b.tested[j];
  }
  EXPECT_GT(marked, 0);
  EXPECT_LT(marked, 64);
}

TEST(HacTest, TheActorTestsThirtyPercentOfPeriodsNoiselessly) {
  RlConfig config;
  config.algo = Algo::kHac;
  config.worker.hidden = {16};
  config.manager.hidden = {16};
  PointTask env;
  const TaskSpec task = TaskFromSpec(env.spec(), Algo::kHac);
  LearnerCore learner(config, task);  // initialised networks to act with
  const WeightsVersion weights = learner.PolicyWeights();
  ActingPolicy dut(config, task, ExplorationConfig{});
  dut.SetWeights(weights);
  nn::Mlp worker(WorkerActorShape(config, task));
  worker.SetParams(weights.net_params[0]);
  Rng rng(21);
  int periods = 0, tested = 0, noiseless_steps = 0, noisy_steps = 0;
  float obs[2] = {0.3f, -0.2f}, ctx[2] = {0.f, 0.f}, action[2], expected[2];
  for (int step = 0; step < 100000; ++step) {
    const bool start = dut.Act(obs, ctx, ActMode::kNoisy, rng, action);
    const float in[4] = {obs[0], obs[1], dut.goal()[0], dut.goal()[1]};
    worker.Infer(in, expected);
    const bool exact = action[0] == expected[0] && action[1] == expected[1];
    if (dut.subgoal_tested()) {
      EXPECT_TRUE(exact) << "step " << step;
      ++noiseless_steps;
    } else {
      noisy_steps += exact ? 0 : 1;
    }
    if (start) {
      ++periods;
      tested += dut.subgoal_tested();
    }
    const float next[2] = {std::clamp(obs[0] + 0.1f * action[0], -1.f, 1.f),
                           std::clamp(obs[1] + 0.1f * action[1], -1.f, 1.f)};
    dut.Advance(obs, next);
    std::copy_n(next, 2, obs);
  }
  ASSERT_EQ(periods, 10000);
  EXPECT_NEAR(static_cast<double>(tested) / periods, 0.30, 0.02);
  EXPECT_EQ(noiseless_steps, tested * 10);
  EXPECT_EQ(noisy_steps, 100000 - noiseless_steps);  // untested steps carry noise
  // outside training (random or deterministic acting) no period is a test
  dut.BeginEpisode();
  for (int step = 0; step < 1000; ++step) {
    dut.Act(obs, ctx, ActMode::kDeterministic, rng, action);
    EXPECT_FALSE(dut.subgoal_tested());
  }
}

TEST(HacTest, TheLearnerPenalisesMissedTestsFromTheChunkMarks) {
  RlConfig config;
  config.algo = Algo::kHac;
  config.seed = 9;
  config.batch_size = 200;
  config.learning_starts = 0;
  config.buffer_transitions = 1000;
  config.worker.hidden = {16};
  config.manager.hidden = {16};
  config.hac_threshold = 0.1;
  config.manager.gamma = 0.99f;
  PointTask env;
  LearnerCore dut(config, TaskFromSpec(env.spec(), Algo::kHac));
  // a tested period that misses (moves 0.1, asked 0.5), one that reaches (moves 0.5, asked 0.5)
  // and an untested miss
  const float a[2] = {-0.5f, 0.f}, b[2] = {0.f, -0.5f}, c[2] = {0.5f, 0.5f};
  const float slow[2] = {0.01f, 0.f}, fast[2] = {0.05f, 0.f}, goal[2] = {0.5f, 0.f};
  TransitionChunk missed = StraightPeriods(1, 10, a, slow, goal, true, 0);
  TransitionChunk reached = StraightPeriods(1, 10, b, fast, goal, true, 0);
  TransitionChunk untested = StraightPeriods(1, 10, c, slow, goal, false, 0);
  reached.actor_id = 1;
  untested.actor_id = 2;
  for (const auto* chunk : {&missed, &reached, &untested}) {
    ASSERT_EQ(dut.Ingest(*chunk), IngestStatus::kAccepted);
  }
  ASSERT_EQ(dut.replay().size_periods(), 3);
  dut.UpdateManagerCritic();
  const ManagerBatch& seen = dut.last_manager_critic_batch();
  int from_missed = 0, penalties = 0;
  for (int j = 0; j < config.batch_size; ++j) from_missed += seen.state(0, j) == a[0];
  for (int j = config.batch_size; j < seen.goal.cols(); ++j) {
    ++penalties;
    EXPECT_EQ(seen.state(0, j), a[0]);               // only the missed test is penalised
    EXPECT_NEAR(seen.reward(0, j), -1000.f, 1e-2f);  // the period's −10 forever at γ = 0.99
    EXPECT_EQ(seen.not_done(0, j), 0.f);
    EXPECT_EQ(seen.goal(0, j), goal[0]);
  }
  EXPECT_GT(from_missed, 0);
  EXPECT_EQ(penalties, from_missed);  // one per sampled missed test, none for the others
}

TEST(HacTest, TheManagerCriticRanksAMissedTestBelowWhatThePeriodAchieved) {
  // point-maze's scale: every period costs −35 (−3.5 a step) and never ends; the tested goal
  // (0.9, 0.9) is missed (the period moves 0.1 along x). The critic must value the missed goal
  // below the achieved one, or the manager's actor climbs towards goals the worker cannot reach
  RlConfig config;
  config.algo = Algo::kHac;
  config.seed = 3;
  config.batch_size = 64;
  config.learning_starts = 0;
  config.buffer_transitions = 1000;
  config.worker.hidden = {16};
  config.manager.hidden = {32, 32};
  config.hac_threshold = 0.1;
  PointTask env;
  LearnerCore dut(config, TaskFromSpec(env.spec(), Algo::kHac));
  const float start[2] = {0.f, 0.f}, slow[2] = {0.01f, 0.f}, goal[2] = {0.9f, 0.9f};
  for (int seq = 0; seq < 20; ++seq) {
    TransitionChunk period = StraightPeriods(1, 10, start, slow, goal, true, seq);
    std::fill(period.reward.begin(), period.reward.end(), -3.5f);
    ASSERT_EQ(dut.Ingest(period), IngestStatus::kAccepted);
  }
  for (int u = 0; u < 1500; ++u) dut.UpdateManagerCritic();
  nn::Matrix in(6, 2);  // [obs; context; goal]: the missed goal, the achieved one
  in.col(0) << 0.f, 0.f, 0.f, 0.f, goal[0], goal[1];
  in.col(1) << 0.f, 0.f, 0.f, 0.f, 10 * slow[0], 10 * slow[1];
  const nn::Matrix q = dut.manager()->critic1().Forward(in);
  EXPECT_LT(q(0, 0), q(0, 1) - 10.f) << "Q(missed) " << q(0, 0) << ", Q(achieved) " << q(0, 1);
}

}  // namespace
}  // namespace cher::rl
