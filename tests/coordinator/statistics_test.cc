// Tests coordinator/statistics.cc against figures computed by hand.
#include "coordinator/statistics.h"

#include <gtest/gtest.h>

#include "common/util/check.h"

namespace cher::coordinator {
namespace {

TEST(StatisticsTest, InterquartileMeanTrimsAQuarterFromEachEnd) {
  EXPECT_DOUBLE_EQ(InterquartileMean({3.0, 1.0, 2.0}), 2.0);  // n < 4: the mean
  // n = 8: drop the two smallest and the two largest
  EXPECT_DOUBLE_EQ(InterquartileMean({100, 1, 2, 3, 4, 5, 6, -100}), (2 + 3 + 4 + 5) / 4.0);
  EXPECT_DOUBLE_EQ(InterquartileMean({10, 0, 1, 2, 3}), 2.0);  // ⌊5/4⌋ = 1 from each end
}

TEST(StatisticsTest, BootstrapIntervalHoldsTheIqmAndIsReproducible) {
  const std::vector<double> seeds = {0.1, 0.4, 0.5, 0.55, 0.9};
  const SeedSummary dut = SummarizeSeeds(seeds);
  EXPECT_EQ(dut.n, 5);
  EXPECT_DOUBLE_EQ(dut.mean, 0.49);
  EXPECT_DOUBLE_EQ(dut.iqm, (0.4 + 0.5 + 0.55) / 3.0);
  EXPECT_LE(dut.ci_low, dut.iqm);
  EXPECT_GE(dut.ci_high, dut.iqm);
  EXPECT_GE(dut.ci_low, 0.1);
  EXPECT_LE(dut.ci_high, 0.9);
  EXPECT_LT(dut.ci_low, dut.ci_high);
  const SeedSummary again = SummarizeSeeds(seeds);
  EXPECT_EQ(again.ci_low, dut.ci_low);
  EXPECT_EQ(again.ci_high, dut.ci_high);
  // identical seeds leave nothing to resample
  const SeedSummary flat = SummarizeSeeds({2.0, 2.0, 2.0});
  EXPECT_EQ(flat.ci_low, 2.0);
  EXPECT_EQ(flat.ci_high, 2.0);
}

TEST(StatisticsTest, StratifiedBootstrapResamplesWithinEachTask) {
  // two tasks on different scales: every resample keeps one value of each, so the pooled IQM
  // (n = 2: the mean) stays between the tasks' own ranges
  const SeedSummary dut = SummarizeStrata({{0.0, 1.0}, {10.0, 11.0}});
  EXPECT_EQ(dut.n, 4);
  EXPECT_DOUBLE_EQ(dut.iqm, (1.0 + 10.0) / 2.0);
  EXPECT_GE(dut.ci_low, InterquartileMean({0.0, 0.0, 10.0, 10.0}));
  EXPECT_LE(dut.ci_high, InterquartileMean({1.0, 1.0, 11.0, 11.0}));
  EXPECT_THROW(SummarizeStrata({{1.0}, {}}), Error);
}

}  // namespace
}  // namespace cher::coordinator
