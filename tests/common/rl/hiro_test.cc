// Tests common/rl/hiro.cc: HIRO's candidate goals, their scores and the relabelled batch the
// manager critic trains on (through common/rl/learner_core.cc).
#include "common/rl/hiro.h"

#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "common/rl/learner_core.h"
#include "support/point_task.h"

namespace cher::rl {
using support::PointTask;
namespace {

// A one-column manager batch of one period (obs_dim 1 or more, relative goals on index 0..).
ManagerBatch OnePeriod(const std::vector<std::vector<float>>& obs,
                       const std::vector<std::vector<float>>& actions,
                       const std::vector<float>& end, const std::vector<float>& goal) {
  const int k = static_cast<int>(obs.size());
  const int obs_dim = static_cast<int>(obs[0].size());
  const int action_dim = static_cast<int>(actions[0].size());
  ManagerBatch b;
  b.state = nn::Matrix::Map(obs[0].data(), obs_dim, 1);
  b.next_state = nn::Matrix::Map(end.data(), obs_dim, 1);
  b.goal = nn::Matrix::Map(goal.data(), static_cast<int>(goal.size()), 1);
  b.period_obs.resize(obs_dim * k, 1);
  b.period_action.resize(action_dim * k, 1);
  for (int i = 0; i < k; ++i) {
    for (int d = 0; d < obs_dim; ++d) b.period_obs(i * obs_dim + d, 0) = obs[i][d];
    for (int d = 0; d < action_dim; ++d) b.period_action(i * action_dim + d, 0) = actions[i][d];
  }
  b.period_length = {k};
  return b;
}

// π(s, g) = g: the action is the goal input itself.
void IdentityPolicy(const nn::Matrix& state, nn::Matrix* action) { *action = state.bottomRows(1); }

TEST(HiroTest, ScoresMatchAHandComputedCase) {
  const GoalSpace goals({0}, {-1.f}, {1.f}, envs::GoalMode::kRelative);
  HiroRelabeler dut(TaskShape{1, 0, 1, 1}, goals, 2, 10, {0.5f});
  // s0 = 0, s1 = 0.5, end s2 = 0.7; a0 = 0.4, a1 = 0.2; stored goal 1.0
  const ManagerBatch b = OnePeriod({{0.f}, {0.5f}}, {{0.4f}, {0.2f}}, {0.7f}, {1.0f});
  Rng rng(3);
  nn::Matrix cand;
  dut.Candidates(b, 0, rng, &cand);
  ASSERT_EQ(cand.cols(), 10);
  EXPECT_FLOAT_EQ(cand(0, 0), 1.0f);  // the original
  EXPECT_FLOAT_EQ(cand(0, 1), 0.7f);  // s_{t+k} − s_t
  for (int c = 2; c < 10; ++c) {
    EXPECT_GE(cand(0, c), -1.f);
    EXPECT_LE(cand(0, c), 1.f);
  }
  // g = 1.0: g̃0 = 1.0, g̃1 = 0 + 1.0 − 0.5 = 0.5; residuals −0.6, −0.3 over σ 0.5: −½(1.44 + 0.36)
  // g = 0.7: g̃0 = 0.7, g̃1 = 0.2; residuals −0.3, 0: −½·0.36
  nn::Matrix two(1, 2);
  two << 1.0f, 0.7f;
  std::vector<double> scores;
  dut.Score(b, 0, two, IdentityPolicy, &scores);
  ASSERT_EQ(scores.size(), 2u);
  EXPECT_NEAR(scores[0], -0.9, 1e-5);
  EXPECT_NEAR(scores[1], -0.18, 1e-5);
}

TEST(HiroTest, AbsoluteGoalsStayFixedAndTheCandidateIsTheEndState) {
  const GoalSpace goals({0}, {-1.f}, {1.f}, envs::GoalMode::kAbsolute);
  HiroRelabeler dut(TaskShape{1, 0, 1, 1}, goals, 2, 2, {0.5f});
  const ManagerBatch b = OnePeriod({{0.f}, {0.5f}}, {{0.4f}, {0.2f}}, {0.7f}, {1.0f});
  Rng rng(3);
  nn::Matrix cand;
  dut.Candidates(b, 0, rng, &cand);
  EXPECT_FLOAT_EQ(cand(0, 1), 0.7f);  // s_{t+k}
  // g = 1.0 held: residuals −0.6, −0.8 → −½(1.44 + 2.56); g = 0.7: −0.3, −0.5 → −½(0.36 + 1)
  std::vector<double> scores;
  dut.Score(b, 0, cand, IdentityPolicy, &scores);
  EXPECT_NEAR(scores[0], -2.0, 1e-5);
  EXPECT_NEAR(scores[1], -0.68, 1e-5);
}

TEST(HiroTest, GaussianCandidatesHaveHalfTheHalfWidth) {
  // bounds ±10: σ = 0.5·10 = 5 around s_{t+k} − s_t = 0 (wide enough that clipping is rare)
  const GoalSpace goals({0}, {-10.f}, {10.f}, envs::GoalMode::kRelative);
  HiroRelabeler dut(TaskShape{1, 0, 1, 1}, goals, 1, 1002, {0.1f});
  const ManagerBatch b = OnePeriod({{0.f}}, {{0.f}}, {0.f}, {3.f});
  Rng rng(7);
  nn::Matrix cand;
  dut.Candidates(b, 0, rng, &cand);
  double sum = 0, sum2 = 0;
  for (int c = 2; c < cand.cols(); ++c) {
    sum += cand(0, c);
    sum2 += cand(0, c) * cand(0, c);
  }
  const double n = cand.cols() - 2;
  const double mean = sum / n;
  EXPECT_NEAR(mean, 0.0, 0.5);  // 3 standard errors of the mean (5 / sqrt(1000) ≈ 0.16)
  EXPECT_NEAR(std::sqrt(sum2 / n - mean * mean), 5.0, 0.4);
}

// π(s, g) = g / (0.1·(k − t)) with t = s[2]: linear in g, and it reaches the goal exactly at the
// period's end, so the true goal is the candidate s_{t+k} − s_t.
constexpr int kK = 10;
void ReachingPolicy(const nn::Matrix& state, nn::Matrix* action) {
  action->resize(2, state.cols());
  for (int j = 0; j < state.cols(); ++j) {
    const float steps_left = static_cast<float>(kK) - state(2, j);
    for (int d = 0; d < 2; ++d) (*action)(d, j) = state(3 + d, j) / (0.1f * steps_left);
  }
}

TEST(HiroTest, RelabellingRecoversTheGoalThatProducedTheActions) {
  const GoalSpace goals({0, 1}, {-1.f, -1.f}, {1.f, 1.f}, envs::GoalMode::kRelative);
  HiroRelabeler dut(TaskShape{3, 0, 2, 2}, goals, kK, 10, {0.1f, 0.1f});
  Rng rng(11);
  constexpr int kBatch = 20;
  ManagerBatch b;
  b.state.resize(3, kBatch);
  b.next_state.resize(3, kBatch);
  b.goal.resize(2, kBatch);
  b.period_obs.resize(3 * kK, kBatch);
  b.period_action.resize(2 * kK, kBatch);
  b.period_length.assign(kBatch, kK);
  nn::Matrix truth(2, kBatch);
  for (int j = 0; j < kBatch; ++j) {
    float s[3] = {static_cast<float>(rng.Uniform(-1, 1)), static_cast<float>(rng.Uniform(-1, 1)),
                  0.f};
    float g[2] = {static_cast<float>(rng.Uniform(-0.8, 0.8)),
                  static_cast<float>(rng.Uniform(-0.8, 0.8))};
    truth.col(j) << g[0], g[1];
    b.state.col(j) << s[0], s[1], s[2];
    b.goal.col(j) << -g[0], g[1] + 0.5f;  // deliberately wrong
    for (int i = 0; i < kK; ++i) {
      nn::Matrix state(5, 1), a;
      state << s[0], s[1], s[2], g[0], g[1];
      ReachingPolicy(state, &a);
      for (int d = 0; d < 3; ++d) b.period_obs(i * 3 + d, j) = s[d];
      for (int d = 0; d < 2; ++d) b.period_action(i * 2 + d, j) = a(d, 0);
      const float next[3] = {s[0] + 0.1f * a(0, 0), s[1] + 0.1f * a(1, 0), s[2] + 1.f};
      goals.Transition(s, g, next, g);  // the actor's h
      std::copy_n(next, 3, s);
    }
    b.next_state.col(j) << s[0], s[1], s[2];
  }
  const double changed = dut.Relabel(&b, ReachingPolicy, rng);
  EXPECT_EQ(changed, 1.0);
  constexpr float kEpsilon = 1e-5f;
  for (int j = 0; j < kBatch; ++j) {
    EXPECT_NEAR(b.goal(0, j), truth(0, j), kEpsilon) << "period " << j;
    EXPECT_NEAR(b.goal(1, j), truth(1, j), kEpsilon) << "period " << j;
  }
}

// Sets a (4 → 4 → 2) worker actor to π(s, g) = tanh(c·g): ReLU pairs pass +g and −g.
void SetLinearWorker(nn::Mlp* actor, float c) {
  ASSERT_EQ(actor->num_params(), 4 * 4 + 4 + 2 * 4 + 2);
  nn::Vector p = nn::Vector::Zero(actor->num_params());
  auto w1 = [&p](int r, int col) -> float& { return p[col * 4 + r]; };
  auto w2 = [&p](int r, int col) -> float& { return p[20 + col * 2 + r]; };
  w1(0, 2) = 1.f;
  w1(1, 2) = -1.f;
  w1(2, 3) = 1.f;
  w1(3, 3) = -1.f;
  w2(0, 0) = c;
  w2(0, 1) = -c;
  w2(1, 2) = c;
  w2(1, 3) = -c;
  actor->SetParams(std::span<const float>(p.data(), p.size()));
}

TEST(HiroTest, TheManagerCriticTrainsOnTheRelabelledGoals) {
  RlConfig config;
  config.algo = Algo::kHiro;
  config.seed = 2;
  config.batch_size = 64;
  config.learning_starts = 0;
  config.buffer_transitions = 1000;
  config.worker.hidden = {4};
  config.manager.hidden = {16};
  PointTask env;
  LearnerCore dut(config, TaskFromSpec(env.spec(), Algo::kHiro));
  SetLinearWorker(&dut.worker().actor(), 5.f);
  const nn::Mlp& actor = dut.worker().actor();
  // periods acted by the worker towards small true goals (tanh(5g) near-linear), stored with a
  // wrong goal; the point moves by 0.1·a per step, as PointTask does away from its walls
  const GoalSpace& goals = dut.task().goals;
  Rng rng(5);
  constexpr int kPeriods = 40;
  std::map<std::pair<float, float>, std::array<float, 2>> truth;  // by start position
  TransitionChunk chunk;
  chunk.run_id = "test";
  chunk.obs_dim = 2;
  chunk.context_dim = 2;
  chunk.goal_dim = 2;
  chunk.action_dim = 2;
  chunk.Resize(kPeriods * 10, 0);
  for (int p = 0; p < kPeriods; ++p) {
    float s[2] = {static_cast<float>(rng.Uniform(-0.5, 0.5)),
                  static_cast<float>(rng.Uniform(-0.5, 0.5))};
    float g[2] = {static_cast<float>(rng.Uniform(-0.05, 0.05)),
                  static_cast<float>(rng.Uniform(-0.05, 0.05))};
    float wrong[2] = {static_cast<float>(rng.Uniform(-1, 1)),
                      static_cast<float>(rng.Uniform(-1, 1))};
    truth[{s[0], s[1]}] = {g[0], g[1]};
    for (int i = 0; i < 10; ++i) {
      const int t = p * 10 + i;
      float in[4] = {s[0], s[1], g[0], g[1]}, a[2];
      actor.Infer(in, a);
      const float next[2] = {s[0] + 0.1f * a[0], s[1] + 0.1f * a[1]};
      for (int d = 0; d < 2; ++d) {
        chunk.obs[t * 2 + d] = s[d];
        chunk.next_obs[t * 2 + d] = next[d];
        chunk.goal[t * 2 + d] = wrong[d];
        chunk.action[t * 2 + d] = a[d];
      }
      chunk.period_start[t] = i == 0;
      goals.Transition(s, g, next, g);
      goals.Transition(s, wrong, next, wrong);
      std::copy_n(next, 2, s);
    }
  }
  ASSERT_EQ(dut.Ingest(chunk), IngestStatus::kAccepted);
  ASSERT_EQ(dut.replay().size_periods(), kPeriods);
  dut.UpdateManagerCritic();
  const ManagerBatch& seen = dut.last_manager_critic_batch();
  ASSERT_EQ(seen.goal.cols(), config.batch_size);
  // the true goal is not among the candidates: s_{t+k} − s_t misses it by what the worker did not
  // reach in 10 steps, |g|·0.5^10 ≈ 5e-5 at most
  constexpr float kEpsilon = 1e-3f;
  for (int j = 0; j < seen.goal.cols(); ++j) {
    const auto it = truth.find({seen.state(0, j), seen.state(1, j)});
    ASSERT_NE(it, truth.end());
    EXPECT_NEAR(seen.goal(0, j), it->second[0], kEpsilon) << "column " << j;
    EXPECT_NEAR(seen.goal(1, j), it->second[1], kEpsilon) << "column " << j;
  }
}

}  // namespace
}  // namespace cher::rl
