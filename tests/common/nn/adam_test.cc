// Tests common/nn/adam.cc.
#include "common/nn/adam.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "common/util/check.h"

namespace cher::nn {
namespace {

TEST(AdamTest, MatchesHandComputedSteps) {
  // two parameters, lr 0.1, β1 0.9, β2 0.999, ε 1e-8, gradients (1, −2), then (0.5, 1), then (0,
  // 4). Float arithmetic: moments are checked to 1e-6 relative, parameters to 1e-6 absolute. The
  // moments are written with the float hyperparameters as stored: 1 − β1 = 1 − 0.9f = 0.100000024
  // and 1 − β2 = 1 − 0.999f = 0.000999987125 (the bias corrections use the same values, so they
  // cancel in the parameter updates).
  AdamConfig config;
  config.learning_rate = 0.1f;
  Adam dut(2, config);
  Vector p(2);
  p << 1.0, -1.0;

  Vector g(2);
  g << 1.0, -2.0;
  dut.Step(g, p);
  // step 1: m = (1−β1)·g = (0.100000024, −0.200000048); v = (1−β2)·g² = (0.000999987125,
  //         0.0039999485); m̂ = g; v̂ = g²;
  // update = lr·g/|g| (up to ε) = (0.1, −0.1): p = (0.9, −0.9)
  EXPECT_NEAR(p[0], 0.9, 1e-6);
  EXPECT_NEAR(p[1], -0.9, 1e-6);
  EXPECT_NEAR(dut.first_moment()[0], 0.100000024, 1e-6 * std::abs(0.100000024));
  EXPECT_NEAR(dut.first_moment()[1], -0.200000048, 1e-6 * std::abs(-0.200000048));
  EXPECT_NEAR(dut.second_moment()[0], 0.000999987125, 1e-6 * std::abs(0.000999987125));
  EXPECT_NEAR(dut.second_moment()[1], 0.0039999485, 1e-6 * std::abs(0.0039999485));

  g << 0.5, 1.0;
  dut.Step(g, p);
  // step 2: m = β1·m + (1−β1)·(0.5, 1) = (0.140000031, −0.0800000143)
  //         v = β2·v + (1−β2)·(0.25, 1) = (0.00124898393, 0.00499593573)
  //         m̂ = m/(1 − β1²) = (0.736842102, −0.421052612)
  //         v̂ = v/(1 − β2²) = (0.624812409, 2.49924963)
  //         update = 0.1·m̂/sqrt(v̂) = (0.093217963, −0.026633704)
  EXPECT_NEAR(dut.first_moment()[0], 0.140000031, 1e-6 * std::abs(0.140000031));
  EXPECT_NEAR(dut.first_moment()[1], -0.0800000143, 1e-6 * std::abs(-0.0800000143));
  EXPECT_NEAR(dut.second_moment()[0], 0.00124898393, 1e-6 * std::abs(0.00124898393));
  EXPECT_NEAR(dut.second_moment()[1], 0.00499593573, 1e-6 * std::abs(0.00499593573));
  EXPECT_NEAR(p[0], 0.9 - 0.093217963, 1e-6);
  EXPECT_NEAR(p[1], -0.9 + 0.026633704, 1e-6);

  g << 0.0, 4.0;
  dut.Step(g, p);
  // step 3: m = β1·m + (1−β1)·(0, 4) = (0.126000025, 0.328000084)
  //         v = β2·v + (1−β2)·(0, 16) = (0.00124773496, 0.0209907339)
  //         m̂ = m/(1 − β1³) = (0.464944641, 1.21033216)
  //         v̂ = v/(1 − β2³) = (0.416333199, 7.00400295)
  //         update = 0.1·m̂/sqrt(v̂) = (0.072057755, 0.045733182)
  EXPECT_NEAR(p[0], 0.9 - 0.093217963 - 0.072057755, 2e-6);
  EXPECT_NEAR(p[1], -0.9 + 0.026633704 - 0.045733182, 2e-6);
  EXPECT_NEAR(dut.first_moment()[1], 0.328000084, 1e-6 * std::abs(0.328000084));
  EXPECT_NEAR(dut.second_moment()[1], 0.0209907339, 1e-6 * std::abs(0.0209907339));
  EXPECT_EQ(dut.step_count(), 3);
}

TEST(AdamTest, EpsilonMattersForTinySecondMoments) {
  // with g = 1e-6 on the first step, update = lr·g/(|g| + ε) = 0.1·1e-6/(1e-6 + 1e-6) = 0.05
  AdamConfig config;
  config.learning_rate = 0.1f;
  config.epsilon = 1e-6f;
  Adam dut(1, config);
  Vector p = Vector::Zero(1);
  Vector g = Vector::Constant(1, 1e-6f);
  dut.Step(g, p);
  EXPECT_NEAR(p[0], -0.05, 1e-6);
}

TEST(AdamTest, RestoredStateContinuesIdentically) {
  Adam a(3), b(3);
  Vector pa = Vector::Zero(3), g(3);
  g << 0.3, -0.1, 2.0;
  a.Step(g, pa);
  a.Step(g * 0.5f, pa);
  Vector pb = pa;
  b.set_state(a.first_moment(), a.second_moment(), a.step_count());
  a.Step(g, pa);
  b.Step(g, pb);
  EXPECT_EQ(pa, pb);
  EXPECT_EQ(b.step_count(), 3);
}

TEST(AdamTest, SizeMismatchThrows) {
  Adam dut(3);
  Vector p = Vector::Zero(3), g = Vector::Zero(2);
  try {
    dut.Step(g, p);
    ADD_FAILURE() << "expected cher::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("expects 3 gradients and parameters, got 2 and 3"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(dut.set_state(Vector::Zero(2), Vector::Zero(3), 1), Error);
  EXPECT_THROW(Adam(-1), Error);
  EXPECT_EQ(dut.step_count(), 0);
}

}  // namespace
}  // namespace cher::nn
