// Tests the CHER manager-actor loss and gradient of common/rl/learner_core.cc against an
// independent evaluation of the loss of DESIGN.md §6 and central finite differences.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "common/rl/learner_core.h"

namespace cher::rl {
namespace {

// A task with a goal on a subset of the observation, so h and the reward index correctly.
TaskSpec SmallTask(envs::GoalMode mode) {
  TaskSpec task;
  task.shape = {/*obs_dim=*/3, /*context_dim=*/1, /*goal_dim=*/2, /*action_dim=*/2};
  task.action_low = {-1.f, -2.f};
  task.action_high = {1.f, 2.f};
  task.goals = GoalSpace({0, 2}, {-1.f, -1.f}, {1.f, 1.f}, mode);
  return task;
}

RlConfig GradientConfig(CooperativeGradientForm form) {
  RlConfig config;
  config.algo = Algo::kCher;
  config.seed = 3;
  config.cg_form = form;
  config.worker.hidden = {8, 8};
  config.manager.hidden = {8, 8};
  return config;
}

ManagerBatch RandomBatch(const TaskShape& s, int batch, uint64_t seed) {
  Rng rng(seed);
  auto fill = [&rng, batch](int rows, double scale) {
    nn::Matrix m(rows, batch);
    for (int j = 0; j < batch; ++j) {
      for (int i = 0; i < rows; ++i) m(i, j) = static_cast<float>(rng.Uniform(-scale, scale));
    }
    return m;
  };
  ManagerBatch b;
  b.state = fill(s.obs_dim + s.context_dim, 1.0);
  b.start_obs = b.state.topRows(s.obs_dim);
  b.worker_obs = fill(s.obs_dim, 1.0);
  b.worker_next_obs = fill(s.obs_dim, 1.0);
  b.worker_action = fill(s.action_dim, 1.0);
  return b;
}

// Initial output layers are tiny (U(±3e-3)); random O(1) weights make every path of the gradient
// (Q_m, r_w, Q_w's action input, π_w's goal input) weigh in the check.
void Randomize(LearnerCore& core, uint64_t seed, double worker_critic_range = 0.6) {
  Rng rng(seed);
  for (nn::Mlp* net : {&core.manager()->actor(), &core.manager()->critic1(), &core.worker().actor(),
                       &core.worker().critic1()}) {
    const double range = net == &core.worker().critic1() ? worker_critic_range : 0.6;
    for (int64_t i = 0; i < net->num_params(); ++i) {
      net->params()[i] = static_cast<float>(rng.Uniform(-range, range));
    }
  }
}

std::vector<float> Infer(const nn::Mlp& net, const std::vector<float>& input) {
  std::vector<float> out(net.output_dim());
  net.Infer(input, out);
  return out;
}

// The loss of DESIGN.md §6 evaluated sample by sample with single-sample inference. `held`
// holds, per sample, the goal fed to the worker critic's goal input in the paper form (g at the
// base parameters); empty means "use the current g" (and is how `held` is computed).
double ReferenceLoss(LearnerCore& core, const ManagerBatch& b, double lambda,
                     std::vector<std::vector<float>>* held, bool fill_held) {
  const TaskSpec& task = core.task();
  const TaskShape& s = task.shape;
  const bool paper = core.config().cg_form == CooperativeGradientForm::kPaper;
  const int batch = static_cast<int>(b.state.cols());
  double q_manager = 0.0, worker_value = 0.0;
  for (int j = 0; j < batch; ++j) {
    const std::vector<float> state(b.state.col(j).data(), b.state.col(j).data() + b.state.rows());
    const std::vector<float> g0 = Infer(core.manager()->actor(), state);
    std::vector<float> manager_in = state;
    manager_in.insert(manager_in.end(), g0.begin(), g0.end());
    q_manager += Infer(core.manager()->critic1(), manager_in)[0];
    // g carried to the worker's step: s_0 + g0 − s_i (relative) or g0 (absolute)
    std::vector<float> g(s.goal_dim);
    for (int i = 0; i < s.goal_dim; ++i) {
      const int idx = task.goals.indices()[i];
      g[i] = task.goals.mode() == envs::GoalMode::kRelative
                 ? b.start_obs(idx, j) + g0[i] - b.worker_obs(idx, j)
                 : g0[i];
    }
    if (fill_held) held->push_back(g);
    const float* s_i = b.worker_obs.col(j).data();
    const double r = task.goals.IntrinsicReward(s_i, g.data(), b.worker_next_obs.col(j).data());
    std::vector<float> critic_in(s_i, s_i + s.obs_dim);
    std::vector<float> action;
    if (paper) {
      std::vector<float> worker_in(s_i, s_i + s.obs_dim);
      worker_in.insert(worker_in.end(), g.begin(), g.end());
      action = Infer(core.worker().actor(), worker_in);
      const std::vector<float>& critic_goal = (*held)[j];  // the critic's goal input is held
      critic_in.insert(critic_in.end(), critic_goal.begin(), critic_goal.end());
    } else {
      action.assign(b.worker_action.col(j).data(), b.worker_action.col(j).data() + s.action_dim);
      critic_in.insert(critic_in.end(), g.begin(), g.end());
    }
    critic_in.insert(critic_in.end(), action.begin(), action.end());
    worker_value += r + Infer(core.worker().critic1(), critic_in)[0];
  }
  return -q_manager / batch - lambda * worker_value / batch;
}

struct GradientCase {
  envs::GoalMode mode;
  CooperativeGradientForm form;
};

class CherGradientTest : public ::testing::TestWithParam<GradientCase> {};

TEST_P(CherGradientTest, WholeManagerGradientMatchesFiniteDifferences) {
  const GradientCase c = GetParam();
  LearnerCore dut(GradientConfig(c.form), SmallTask(c.mode));
  Randomize(dut, 23, 2.0);
  const ManagerBatch batch = RandomBatch(dut.task().shape, 6, 17);
  const double lambda = 0.8;  // large, so the cooperative term weighs as much as Q_m

  std::vector<std::vector<float>> held;
  const double reference = ReferenceLoss(dut, batch, lambda, &held, /*fill_held=*/true);
  const double loss = dut.ManagerActorLoss(batch, lambda, /*with_grad=*/true);
  EXPECT_NEAR(loss, reference, 1e-5 * (1.0 + std::abs(reference)));
  const nn::Vector analytic = dut.manager()->actor().grads();

  // central differences in every manager-actor parameter
  nn::Vector& params = dut.manager()->actor().params();
  nn::Vector numeric(params.size());
  const float h = 2e-3f;
  for (int64_t p = 0; p < params.size(); ++p) {
    const float saved = params[p];
    params[p] = saved + h;
    const double up = ReferenceLoss(dut, batch, lambda, &held, false);
    params[p] = saved - h;
    const double down = ReferenceLoss(dut, batch, lambda, &held, false);
    params[p] = saved;
    numeric[p] = static_cast<float>((up - down) / (2.0 * h));
  }
  const double error = (analytic - numeric).norm() / (analytic.norm() + numeric.norm());
  EXPECT_LT(error, 1e-2) << "analytic norm " << analytic.norm() << ", numeric " << numeric.norm();
  EXPECT_GT(analytic.norm(), 1e-4) << "a zero gradient would pass trivially";
}

INSTANTIATE_TEST_SUITE_P(
    FormsAndModes, CherGradientTest,
    ::testing::Values(GradientCase{envs::GoalMode::kRelative, CooperativeGradientForm::kPaper},
                      GradientCase{envs::GoalMode::kAbsolute, CooperativeGradientForm::kPaper},
                      GradientCase{envs::GoalMode::kRelative, CooperativeGradientForm::kCode},
                      GradientCase{envs::GoalMode::kAbsolute, CooperativeGradientForm::kCode}));

TEST(CherGradientFormTest, PaperAndCodeFormsDiffer) {
  LearnerCore paper(GradientConfig(CooperativeGradientForm::kPaper),
                    SmallTask(envs::GoalMode::kRelative));
  LearnerCore code(GradientConfig(CooperativeGradientForm::kCode),
                   SmallTask(envs::GoalMode::kRelative));
  // a steep worker critic, so its terms (where the forms differ) weigh against the common r_w
  Randomize(paper, 29, 2.0);
  Randomize(code, 29, 2.0);
  const ManagerBatch batch = RandomBatch(paper.task().shape, 6, 19);
  // the cooperative part of each gradient: with λ minus without
  auto cooperative_part = [&batch](LearnerCore& core) {
    core.ManagerActorLoss(batch, 0.0, true);
    const nn::Vector plain = core.manager()->actor().grads();
    core.ManagerActorLoss(batch, 0.8, true);
    return nn::Vector(core.manager()->actor().grads() - plain);
  };
  const nn::Vector a = cooperative_part(paper);
  const nn::Vector b = cooperative_part(code);
  // the reward term is common to both; the critic terms differ
  EXPECT_GT((a - b).norm(), 0.05 * (a.norm() + b.norm()))
      << "paper " << a.norm() << ", code " << b.norm() << ", difference " << (a - b).norm();
  // without cooperation both are plain DDPG on the manager critic
  paper.ManagerActorLoss(batch, 0.0, true);
  code.ManagerActorLoss(batch, 0.0, true);
  EXPECT_EQ(paper.manager()->actor().grads(), code.manager()->actor().grads());
}

}  // namespace
}  // namespace cher::rl
