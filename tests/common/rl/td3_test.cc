// Tests common/rl/td3.cc: target and loss values against a hand computation on a tiny batch.
#include "common/rl/td3.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/nn/threads.h"
#include "common/rl/learner_core.h"
#include "common/util/check.h"
#include "support/point_task.h"

namespace cher::rl {
using support::PointTask;
namespace {

// A hand evaluation of an MLP from its flat parameters (layout documented in mlp.h: per layer
// the column-major out × in weights, then the bias), independent of the library's kernels.
std::vector<double> HandForward(const nn::Mlp& net, std::vector<double> x) {
  const nn::MlpShape& shape = net.shape();
  std::vector<int> sizes = {shape.input_dim};
  sizes.insert(sizes.end(), shape.hidden.begin(), shape.hidden.end());
  sizes.push_back(shape.output_dim);
  const float* p = net.params().data();
  for (size_t l = 0; l + 1 < sizes.size(); ++l) {
    const int in = sizes[l], out = sizes[l + 1];
    std::vector<double> y(out, 0.0);
    for (int o = 0; o < out; ++o) {
      for (int i = 0; i < in; ++i) y[o] += p[i * out + o] * x[i];
      y[o] += p[in * out + o];
    }
    p += in * out + out;
    const bool last = l + 2 == sizes.size();
    for (int o = 0; o < out; ++o) {
      if (!last) {
        y[o] = std::max(0.0, y[o]);
      } else if (shape.output == nn::OutputActivation::kTanhScaled) {
        y[o] = shape.output_low[o] +
               (std::tanh(y[o]) + 1.0) * 0.5 * (shape.output_high[o] - shape.output_low[o]);
      }
    }
    x = y;
  }
  return x;
}

void RandomizeAll(Td3& dut, uint64_t seed) {
  Rng rng(seed);
  for (nn::Mlp* net : {&dut.actor(), &dut.critic1(), &dut.critic2(), &dut.actor_target(),
                       &dut.critic1_target(), &dut.critic2_target()}) {
    for (int64_t i = 0; i < net->num_params(); ++i) {
      net->params()[i] = static_cast<float>(rng.Uniform(-1, 1));
    }
  }
}

double HandHuber(double x) { return std::abs(x) <= 1 ? 0.5 * x * x : std::abs(x) - 0.5; }

TEST(Td3Test, TargetAndLossEqualHandComputation) {
  Td3Config config;
  config.hidden = {4};
  config.gamma = 0.9f;
  config.target_noise = 0.0f;  // no smoothing: the target is deterministic
  Rng init(1);
  Td3 dut("test", 2, {-2.f}, {2.f}, config, init);
  RandomizeAll(dut, 2);
  nn::Matrix state(2, 3), action(1, 3), reward(1, 3), next_state(2, 3), not_done(1, 3);
  state << 0.1f, -0.5f, 0.9f, 0.3f, 0.2f, -0.7f;
  action << 0.5f, -1.5f, 1.0f;
  reward << 1.0f, -4.0f, 3.0f;  // large rewards put residuals in Huber's linear part
  next_state << 0.2f, -0.1f, 0.4f, 0.8f, -0.3f, 0.0f;
  not_done << 1.f, 0.f, 1.f;

  std::vector<double> target(3);
  double loss = 0.0;
  for (int j = 0; j < 3; ++j) {
    const std::vector<double> s_next = {next_state(0, j), next_state(1, j)};
    const double a_next = HandForward(dut.actor_target(), s_next)[0];
    const std::vector<double> critic_next = {s_next[0], s_next[1], a_next};
    const double q_min = std::min(HandForward(dut.critic1_target(), critic_next)[0],
                                  HandForward(dut.critic2_target(), critic_next)[0]);
    target[j] = reward(0, j) + 0.9 * not_done(0, j) * q_min;
    const std::vector<double> critic_in = {state(0, j), state(1, j), action(0, j)};
    loss += (HandHuber(HandForward(dut.critic1(), critic_in)[0] - target[j]) +
             HandHuber(HandForward(dut.critic2(), critic_in)[0] - target[j])) /
            3.0;
  }
  Rng rng(3);
  const nn::Matrix values = dut.TargetValues(reward, next_state, not_done, rng);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(values(0, j), target[j], 1e-5);
  const CriticStats stats = dut.UpdateCritics(state, action, reward, next_state, not_done, rng);
  EXPECT_NEAR(stats.loss, loss, 1e-5);
}

TEST(Td3Test, TargetPolicyNoiseIsClipped) {
  Td3Config config;
  config.hidden = {4};
  config.target_noise = 100.0f;  // σ = 100 · half-range
  config.target_noise_clip = 0.5f;
  config.gamma = 1.0f;
  Rng init(1);
  Td3 dut("test", 1, {-10.f}, {10.f}, config, init);
  // a critic that reports its action input: Q(s, a) = a (ReLU of ±a summed)
  nn::Vector& c = dut.critic1_target().params();
  c.setZero();
  // weights 2 × 4: hidden 0 = relu(a), hidden 1 = relu(−a); output = h0 − h1
  c[1 * 4 + 0] = 1.f;
  c[1 * 4 + 1] = -1.f;
  c[2 * 4 + 4 + 0] = 1.f;
  c[2 * 4 + 4 + 1] = -1.f;
  dut.critic2_target().params() = c;
  dut.actor_target().params().setZero();  // π'(s') = 0
  nn::Matrix reward = nn::Matrix::Zero(1, 200), next_state = nn::Matrix::Zero(1, 200);
  nn::Matrix not_done = nn::Matrix::Ones(1, 200);
  Rng rng(4);
  const nn::Matrix values = dut.TargetValues(reward, next_state, not_done, rng);
  // noise clipped at 0.5 · half-range = 5: the target action never leaves ±5, and with σ = 1000
  // nearly every draw lands on the clip
  int at_clip = 0;
  for (int j = 0; j < 200; ++j) {
    EXPECT_LE(std::abs(values(0, j)), 5.0 + 1e-4);
    at_clip += std::abs(std::abs(values(0, j)) - 5.0) < 1e-4;
  }
  EXPECT_GE(at_clip, 190);
}

TEST(Td3Test, DivergedGradientStopsWithNamedNetwork) {
  Td3Config config;
  config.hidden = {4};
  Rng init(1);
  Td3 dut("worker", 2, {-1.f}, {1.f}, config, init);
  // a diverged critic: its value is NaN (the output bias, the last parameter); the fused ReLU of
  // the kernels maps a NaN pre-activation of a hidden unit to 0, so a NaN there would not show
  dut.critic1().params()[dut.critic1().num_params() - 1] = std::nanf("");
  const nn::Vector actor_before = dut.actor().params();
  nn::Matrix state = nn::Matrix::Ones(2, 4), action = nn::Matrix::Zero(1, 4);
  nn::Matrix reward = nn::Matrix::Ones(1, 4), not_done = nn::Matrix::Ones(1, 4);
  Rng rng(2);
  try {
    dut.UpdateCritics(state, action, reward, state, not_done, rng);
    FAIL() << "a NaN gradient must stop the update";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("worker critic 1"), std::string::npos) << e.what();
  }
  EXPECT_EQ(dut.actor().params(), actor_before);
}

// A worker TD3 of `hidden` widths and one actor step on a random batch of `batch`: its loss and
// every parameter after it.
struct ActorStepBits {
  double loss = 0.0;
  nn::Vector actor, critic1;
  bool operator==(const ActorStepBits&) const = default;
};

ActorStepBits OneActorStep(Td3& dut, int batch) {
  Rng rng(5);
  nn::Matrix state(dut.state_dim(), batch);
  for (int64_t i = 0; i < state.size(); ++i) state.data()[i] = static_cast<float>(rng.Normal());
  ActorStepBits bits;
  bits.loss = dut.UpdateActor(state);
  bits.actor = dut.actor().params();
  bits.critic1 = dut.critic1().params();
  return bits;
}

Td3 WorkerOf(const std::vector<int>& hidden) {
  Td3Config config;
  config.hidden = hidden;
  Rng init(3);
  return Td3("worker", 6, {-1.f, -2.f}, {1.f, 0.5f}, config, init);
}

TEST(Td3Test, ThePipelinedActorStepIsTheWholeStepsBits) {
  // 100 columns: three whole pieces and a ragged one; at one thread the step runs whole, at two
  // and three pipelined, and inside a side-by-side task (the pool busy) pipelined on one thread
  for (const int batch : {100, 64}) {
    Td3 one = WorkerOf({48, 40});
    const ActorStepBits expected = OneActorStep(one, batch);
    for (const int threads : {2, 3}) {
      nn::SetThreads(threads);
      Td3 dut = WorkerOf({48, 40});
      dut.ForceSchedule(UpdateSchedule::kOwned);
      EXPECT_TRUE(OneActorStep(dut, batch) == expected) << threads << " threads, batch " << batch;
    }
    nn::SetThreads(2);
    Td3 inside = WorkerOf({48, 40});
    inside.ForceSchedule(UpdateSchedule::kOwned);
    ActorStepBits got;
    auto task = [&](int t) {
      if (t == 0) got = OneActorStep(inside, batch);
    };
    nn::RunSideBySide(2, task);
    nn::SetThreads(1);
    EXPECT_TRUE(got == expected) << "inside a side-by-side task, batch " << batch;
  }
}

// The parameters of every net after `updates` full TD3 updates (critics, actor, targets) of a
// worker on random batches of 128, each update under `schedule(u)` (nullopt: the tuner's).
template <typename Schedule>
std::vector<nn::Vector> ParamsAfterUpdates(int updates, Schedule schedule) {
  Td3 dut = WorkerOf({64, 48});
  Rng rng(9);
  const int batch = 128;
  const auto random = [&](int rows) {
    nn::Matrix m(rows, batch);
    for (int64_t i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.Normal());
    return m;
  };
  for (int u = 0; u < updates; ++u) {
    dut.ForceSchedule(schedule(u));
    const nn::Matrix state = random(6), action = random(2).cwiseMax(-1.f).cwiseMin(0.5f);
    const nn::Matrix reward = random(1), next_state = random(6);
    const nn::Matrix not_done = nn::Matrix::Ones(1, batch);
    dut.UpdateCritics(state, action, reward, next_state, not_done, rng);
    if (u % 2 == 1) {
      dut.UpdateActor(state);
      dut.UpdateTargets();
    }
  }
  std::vector<nn::Vector> params;
  for (nn::Mlp* net : {&dut.actor(), &dut.critic1(), &dut.critic2(), &dut.actor_target(),
                       &dut.critic1_target(), &dut.critic2_target()}) {
    params.push_back(net->params());
  }
  return params;
}

TEST(Td3Test, EveryScheduleGivesOneThreadsBits) {
  using S = std::optional<UpdateSchedule>;
  const auto free = [](int) { return S(); };
  // enough updates for the tuner's probe to run blocks under each of the three schedules
  constexpr int kUpdates = kUpdateSchedules * ScheduleTuner::kBlockUpdates + 4;
  const auto expected = ParamsAfterUpdates(kUpdates, free);
  for (const int threads : {2, 3}) {
    nn::SetThreads(threads);
    for (const UpdateSchedule forced :
         {UpdateSchedule::kSplit, UpdateSchedule::kOwned, UpdateSchedule::kOneThread}) {
      EXPECT_TRUE(ParamsAfterUpdates(kUpdates, [forced](int) { return S(forced); }) == expected)
          << threads << " threads, " << UpdateScheduleName(forced);
    }
    // changing schedule between updates, and the tuner's own choice
    EXPECT_TRUE(ParamsAfterUpdates(kUpdates,
                                   [](int u) {
                                     return S(static_cast<UpdateSchedule>(u % kUpdateSchedules));
                                   }) == expected)
        << threads << " threads, alternating";
    EXPECT_TRUE(ParamsAfterUpdates(kUpdates, free) == expected) << threads << " threads, tuned";
  }
  nn::SetThreads(1);
}

TEST(Td3Test, ADivergedPipelinedActorStepStopsWithNamedNetwork) {
  nn::SetThreads(2);
  Td3 dut = WorkerOf({16});
  dut.ForceSchedule(UpdateSchedule::kOwned);
  // critic 1's output weights NaN: its input gradient, and so the actor's gradient, is NaN
  const int64_t n = dut.critic1().num_params();
  dut.critic1().params().segment(n - 17, 16).setConstant(std::nanf(""));
  const nn::Vector actor_before = dut.actor().params();
  try {
    OneActorStep(dut, 128);
    ADD_FAILURE() << "a NaN gradient must stop the actor step";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("worker actor gradient is not finite"), std::string::npos)
        << e.what();
  }
  nn::SetThreads(1);
  EXPECT_EQ(dut.actor().params(), actor_before);
}

TEST(Td3Test, NonFinitePolicyIsNeverPublished) {
  RlConfig config;
  config.algo = Algo::kCher;
  config.worker.hidden = {4};
  config.manager.hidden = {4};
  PointTask env;
  LearnerCore dut(config, TaskFromSpec(env.spec(), config.algo));
  EXPECT_EQ(dut.PolicyWeights().net_names.size(), 2u);
  dut.manager()->actor().params()[0] = std::nanf("");
  try {
    dut.PolicyWeights();
    FAIL() << "non-finite weights must not be published";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("manager_actor"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cher::rl
