// Tests common/util/rng.cc.
#include "common/util/rng.h"

#include <cmath>

#include <gtest/gtest.h>

#include "common/util/check.h"

namespace cher {
namespace {

TEST(RngTest, SameSeedSameSequence) {
  Rng a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const uint64_t x = a.NextU64();
    EXPECT_EQ(x, b.NextU64());
    differs |= x != c.NextU64();
  }
  EXPECT_TRUE(differs);
}

TEST(RngTest, StreamsDiffer) {
  Rng a(7, 0), b(7, 1);
  EXPECT_NE(a.NextU64(), b.NextU64());
}

TEST(RngTest, RestoredStateContinuesIdentically) {
  Rng dut(5);
  dut.Normal();  // leaves a cached deviate in the state
  const Rng::State saved = dut.state();
  const double expected_first = dut.Normal();
  const uint64_t expected_second = dut.NextU64();
  Rng restored(999);
  restored.set_state(saved);
  EXPECT_EQ(restored.Normal(), expected_first);
  EXPECT_EQ(restored.NextU64(), expected_second);
}

TEST(RngTest, MomentsOfDistributions) {
  Rng dut(1);
  const int n = 200000;
  double sum_u = 0, sum_n = 0, sum_n2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = dut.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum_u += u;
    const double z = dut.Normal();
    sum_n += z;
    sum_n2 += z * z;
  }
  EXPECT_NEAR(sum_u / n, 0.5, 0.005);
  EXPECT_NEAR(sum_n / n, 0.0, 0.01);
  EXPECT_NEAR(sum_n2 / n, 1.0, 0.01);
}

TEST(RngTest, BelowStaysInRangeAndCoversIt) {
  Rng dut(3);
  int counts[7] = {};
  for (int i = 0; i < 7000; ++i) {
    const uint64_t k = dut.Below(7);
    ASSERT_LT(k, 7u);
    ++counts[k];
  }
  for (int c : counts) EXPECT_GT(c, 800);
  EXPECT_THROW(dut.Below(0), Error);
}

}  // namespace
}  // namespace cher
