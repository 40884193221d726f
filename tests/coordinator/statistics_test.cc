// Tests coordinator/statistics.cc against figures computed by hand.
#include "coordinator/statistics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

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

TEST(StatisticsTest, StudentTMatchesClosedFormsAndTables) {
  // df = 1 is the Cauchy distribution: P(T ≤ t) = 1/2 + atan(t)/π; at t = 1 that is 3/4
  EXPECT_NEAR(StudentTCdf(1.0, 1.0), 0.75, 1e-12);
  EXPECT_NEAR(StudentTCdf(-3.0, 1.0), 0.5 + std::atan(-3.0) / M_PI, 1e-12);
  // df = 2: P(T ≤ t) = 1/2 + t / (2 √(2 + t²)); at t = √2 that is 1/2 + √2/4
  EXPECT_NEAR(StudentTCdf(std::sqrt(2.0), 2.0), 0.5 + std::sqrt(2.0) / 4.0, 1e-12);
  EXPECT_DOUBLE_EQ(StudentTCdf(0.0, 7.3), 0.5);
  // two-sided p = 2 (1 − P(T ≤ |t|)); the references integrate the t density by Simpson's rule
  // over [0, |t|] with 200 000 intervals (python3, math.lgamma only): 0.1019394788 for t = 2 at
  // df = 5, 0.0500117718 for t = 2.228 at df = 10, 0.1755630928 for t = 1.5 at df = 7.3
  EXPECT_NEAR(2.0 * (1.0 - StudentTCdf(2.0, 5.0)), 0.1019394788, 1e-9);
  EXPECT_NEAR(2.0 * (1.0 - StudentTCdf(2.228, 10.0)), 0.0500117718, 1e-9);
  EXPECT_NEAR(2.0 * StudentTCdf(-1.5, 7.3), 0.1755630928, 1e-9);
  // the 97.5 % quantile at df = 4 is 2.776445 in every t table (bisection on the same integral
  // gives 2.77644511); at df = 1 it is tan(0.475 π)
  EXPECT_NEAR(StudentTQuantile(0.975, 4.0), 2.77644511, 1e-7);
  EXPECT_NEAR(StudentTQuantile(0.975, 1.0), std::tan(0.475 * M_PI), 1e-9);
  EXPECT_NEAR(StudentTQuantile(0.025, 4.0), -StudentTQuantile(0.975, 4.0), 1e-12);
  EXPECT_THROW(StudentTCdf(1.0, 0.0), Error);
}

TEST(StatisticsTest, IntervalSwitchesFromRangeToTIntervalAtFiveSeeds) {
  const SeedInterval one = SummarizeSeedInterval({0.7});
  EXPECT_FALSE(one.has_interval);
  EXPECT_EQ(one.method, "no interval (n = 1)");
  EXPECT_EQ(one.coverage, 0.0);

  // n = 2..4: the range, covering the median unless all n seeds fall on one side of it
  const SeedInterval two = SummarizeSeedInterval({0.4, 0.2});
  EXPECT_EQ(two.method, "range (n = 2)");
  EXPECT_DOUBLE_EQ(two.coverage, 0.5);  // 1 − 2 · 1/4
  const SeedInterval three = SummarizeSeedInterval({0.3, 0.9, 0.5});
  EXPECT_EQ(three.method, "range (n = 3)");
  EXPECT_EQ(three.low, 0.3);
  EXPECT_EQ(three.high, 0.9);
  EXPECT_DOUBLE_EQ(three.coverage, 0.75);  // 1 − 2 · 1/8
  EXPECT_EQ(three.covers, "the population median");
  EXPECT_EQ(three.values, (std::vector<double>{0.3, 0.9, 0.5}));
  EXPECT_DOUBLE_EQ(three.mean, (0.3 + 0.9 + 0.5) / 3.0);
  const SeedInterval four = SummarizeSeedInterval({4.0, 1.0, 3.0, 2.0});
  EXPECT_EQ(four.method, "range (n = 4)");
  EXPECT_EQ(four.low, 1.0);
  EXPECT_EQ(four.high, 4.0);
  EXPECT_DOUBLE_EQ(four.coverage, 0.875);  // 1 − 2 · 1/16

  const SeedInterval five = SummarizeSeedInterval({1.0, 2.0, 3.0, 4.0, 5.0});
  EXPECT_TRUE(five.has_interval);
  EXPECT_EQ(five.method, "95 % t-interval of the mean (n = 5)");
  EXPECT_EQ(five.covers, "the population mean");
  EXPECT_EQ(five.coverage, 0.95);
  // mean 3, s² = (4 + 1 + 0 + 1 + 4) / 4 = 2.5, s/√5 = √0.5; t(0.975, 4) = 2.776445105, so the
  // half-width is 2.776445105 · 0.707106781 = 1.963243
  EXPECT_DOUBLE_EQ(five.mean, 3.0);
  EXPECT_NEAR(five.low, 3.0 - 1.963243, 1e-6);
  EXPECT_NEAR(five.high, 3.0 + 1.963243, 1e-6);
  EXPECT_EQ(SummarizeSeedInterval({1, 2, 3, 4, 5, 6, 7}).method,
            "95 % t-interval of the mean (n = 7)");
}

TEST(StatisticsTest, RangeIsNeverLabelledNinetyFivePercent) {
  for (const std::vector<double>& seeds :
       {std::vector<double>{1.0, 2.0}, {1.0, 2.0, 3.0}, {1.0, 2.0, 3.0, 4.0}}) {
    const SeedInterval dut = SummarizeSeedInterval(seeds);
    EXPECT_EQ(dut.method.find("95"), std::string::npos) << dut.method;
    EXPECT_EQ(dut.method.find("range"), 0u) << dut.method;
    EXPECT_LT(dut.coverage, 0.9) << dut.method;
    // the IQM's bootstrap stays available, and at n ≤ 4 it spans the range
    EXPECT_EQ(dut.iqm_bootstrap_low, dut.low);
    EXPECT_EQ(dut.iqm_bootstrap_high, dut.high);
  }
}

TEST(StatisticsTest, ThreeSeedsThatAllWin) {
  // A = {4, 5, 6} against B = {1, 2, 3}: of the C(6, 3) = 20 splits only the observed one gives
  // a difference of +3, and only its mirror −3
  const PairComparison dut = ComparePair({4.0, 5.0, 6.0}, {1.0, 2.0, 3.0});
  EXPECT_DOUBLE_EQ(dut.mean_difference, 3.0);
  EXPECT_EQ(dut.permutation_splits, 20);
  EXPECT_EQ(dut.permutation_method, "exact permutation (all 20 splits)");
  EXPECT_DOUBLE_EQ(dut.permutation_p_greater, 1.0 / 20.0);
  EXPECT_DOUBLE_EQ(dut.permutation_p, 2.0 / 20.0);
  // every pair is a win, in every resample too
  EXPECT_EQ(dut.probability_of_improvement, 1.0);
  EXPECT_EQ(dut.probability_of_improvement_low, 1.0);
  EXPECT_EQ(dut.probability_of_improvement_high, 1.0);
  EXPECT_EQ(dut.probability_of_improvement_method, "95 % percentile bootstrap (2000 resamples)");
  // s² = 1 on each side: t = 3 / √(1/3 + 1/3) = √13.5 = 3.674235, and
  // df = (2/3)² / ((1/3)²/2 + (1/3)²/2) = 4; the Simpson integral gives p = 0.0213116411
  ASSERT_TRUE(dut.has_welch);
  EXPECT_NEAR(dut.welch_t, std::sqrt(13.5), 1e-12);
  EXPECT_NEAR(dut.welch_df, 4.0, 1e-12);
  EXPECT_NEAR(dut.welch_p, 0.0213116411, 1e-9);
}

TEST(StatisticsTest, ThreeSeedsWithTies) {
  // x = {1, 2, 2}, y = {2, 2, 3}. P(X > Y): x = 1 wins none of its 3 pairs; each x = 2 ties
  // twice (2 · 0.5) and loses to 3, so 0 + 1 + 1 = 2 of 9 pairs
  const PairComparison dut = ComparePair({1.0, 2.0, 2.0}, {2.0, 2.0, 3.0});
  EXPECT_DOUBLE_EQ(dut.probability_of_improvement, 2.0 / 9.0);
  EXPECT_GE(dut.probability_of_improvement_low, 0.0);
  EXPECT_LE(dut.probability_of_improvement_low, dut.probability_of_improvement_high);
  EXPECT_LE(dut.probability_of_improvement_high, 1.0);
  // the pooled {1, 2, 2, 2, 2, 3} split into groups of 3 (difference = (2 sum_A − 12) / 3):
  //   1 and 3 with one 2: sum 6,  4 splits;   1 with two 2s: sum 5, 6 splits;
  //   3 with two 2s:      sum 7,  6 splits;   three 2s:      sum 6, 4 splits.
  // Observed sum 5, difference −2/3. |difference| ≥ 2/3 for sums 5 and 7: 12 of 20;
  // difference ≥ −2/3 for all 20
  EXPECT_DOUBLE_EQ(dut.mean_difference, -2.0 / 3.0);
  EXPECT_DOUBLE_EQ(dut.permutation_p, 12.0 / 20.0);
  EXPECT_DOUBLE_EQ(dut.permutation_p_greater, 1.0);
  // the other way round (observed +2/3) only sum 7 reaches it: 6 of 20
  const PairComparison reverse = ComparePair({2.0, 2.0, 3.0}, {1.0, 2.0, 2.0});
  EXPECT_DOUBLE_EQ(reverse.permutation_p, 12.0 / 20.0);
  EXPECT_DOUBLE_EQ(reverse.permutation_p_greater, 6.0 / 20.0);
  EXPECT_DOUBLE_EQ(reverse.probability_of_improvement, 1.0 - 2.0 / 9.0);
  // s² = 1/3 on each side: t = (−2/3) / √(1/9 + 1/9) = −√2, df = (2/9)² / (2 (1/9)² / 2) = 4;
  // the Simpson integral gives p = 0.2301996411
  EXPECT_NEAR(dut.welch_t, -std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(dut.welch_df, 4.0, 1e-12);
  EXPECT_NEAR(dut.welch_p, 0.2301996411, 1e-9);
}

TEST(StatisticsTest, ImprovementBootstrapResamplesEachSide) {
  // x = {1} against y = {0, 2}: P(X > Y) = 1/2. A resample of y is {0, 0}, {0, 2} / {2, 0} or
  // {2, 2} with probability 1/4, 1/2, 1/4, giving 1, 1/2, 0; a quarter of the mass at each end
  // puts the 2.5 % and 97.5 % percentiles at 0 and 1
  const PairComparison dut = ComparePair({1.0}, {0.0, 2.0});
  EXPECT_EQ(dut.probability_of_improvement, 0.5);
  EXPECT_EQ(dut.probability_of_improvement_low, 0.0);
  EXPECT_EQ(dut.probability_of_improvement_high, 1.0);
  // the same with the sides swapped: x is resampled too
  const PairComparison swapped = ComparePair({0.0, 2.0}, {1.0});
  EXPECT_EQ(swapped.probability_of_improvement_low, 0.0);
  EXPECT_EQ(swapped.probability_of_improvement_high, 1.0);
}

TEST(StatisticsTest, TenSeedsAgainstTenEnumerateEverySplit) {
  const std::vector<double> a = {0.62, 0.71, 0.55, 0.80, 0.68, 0.74, 0.59, 0.77, 0.66, 0.70};
  const std::vector<double> b = {0.58, 0.64, 0.49, 0.61, 0.72, 0.53, 0.60, 0.57, 0.66, 0.51};
  const PairComparison dut = ComparePair(a, b);
  EXPECT_EQ(dut.permutation_splits, 184756);  // C(20, 10)
  EXPECT_EQ(dut.permutation_method, "exact permutation (all 184756 splits)");
  // python3: itertools.combinations over all C(20, 10) splits of the values in integer
  // hundredths, comparing n_B·sum_A − n_A·sum_B exactly: 3182 (two-sided) and 1591 (A > B)
  EXPECT_DOUBLE_EQ(dut.permutation_p, 3182.0 / 184756.0);
  EXPECT_DOUBLE_EQ(dut.permutation_p_greater, 1591.0 / 184756.0);
  // the same script counts 80 wins and one tie (0.66 against 0.66) in the 100 pairs
  EXPECT_DOUBLE_EQ(dut.probability_of_improvement, 80.5 / 100.0);
  EXPECT_LE(dut.probability_of_improvement_low, dut.probability_of_improvement);
  EXPECT_GE(dut.probability_of_improvement_high, dut.probability_of_improvement);
  EXPECT_LT(dut.probability_of_improvement_high - dut.probability_of_improvement_low, 0.6);
  // python3's statistics.variance and the Simpson integral of the t density at real-valued df:
  // t = 2.7077524381, df = 17.7890242195, p = 0.0145164124
  EXPECT_NEAR(dut.welch_t, 2.7077524381, 1e-9);
  EXPECT_NEAR(dut.welch_df, 17.7890242195, 1e-9);
  EXPECT_NEAR(dut.welch_p, 0.0145164124, 1e-9);
  // the same seed gives the same report
  const PairComparison again = ComparePair(a, b);
  EXPECT_EQ(again.probability_of_improvement_low, dut.probability_of_improvement_low);
  EXPECT_EQ(again.probability_of_improvement_high, dut.probability_of_improvement_high);
}

TEST(StatisticsTest, ElevenSeedsDrawRandomSplits) {
  const std::vector<double> a = {0.62, 0.71, 0.55, 0.80, 0.68, 0.74, 0.59, 0.77, 0.66, 0.70, 0.52};
  const std::vector<double> b = {0.58, 0.64, 0.49, 0.61, 0.72, 0.53, 0.60, 0.57, 0.66, 0.69, 0.63};
  const PairComparison dut = ComparePair(a, b);
  EXPECT_EQ(dut.permutation_method,
            "Monte Carlo permutation (10000 random splits and the observed one)");
  EXPECT_EQ(dut.permutation_splits, 10001);
  // the same itertools script over all C(22, 11) = 705 432 splits: 82 756 two-sided
  // (p = 0.1173) and 41 378 for A > B (0.0587); 10 000 draws have a standard error of 0.0032
  EXPECT_NEAR(dut.permutation_p, 82756.0 / 705432.0, 0.015);
  EXPECT_NEAR(dut.permutation_p_greater, 41378.0 / 705432.0, 0.012);
  EXPECT_EQ(ComparePair(a, b).permutation_p, dut.permutation_p);
}

TEST(StatisticsTest, WelchWithoutVarianceOrWithOneSeed) {
  // no spread on either side: equal means are not different at all, unequal ones certainly are
  const PairComparison same = ComparePair({1.0, 1.0, 1.0}, {1.0, 1.0});
  EXPECT_EQ(same.welch_t, 0.0);
  EXPECT_EQ(same.welch_p, 1.0);
  EXPECT_EQ(same.permutation_p, 1.0);  // every split ties
  EXPECT_EQ(same.probability_of_improvement, 0.5);
  // the same with values whose computed mean would round away from them (3 · 0.1 / 3 ≠ 0.1)
  const PairComparison tenths = ComparePair({0.1, 0.1, 0.1}, {0.1, 0.1});
  EXPECT_EQ(tenths.mean_difference, 0.0);
  EXPECT_EQ(tenths.welch_p, 1.0);
  const PairComparison apart = ComparePair({2.0, 2.0}, {1.0, 1.0});
  EXPECT_EQ(apart.welch_t, std::numeric_limits<double>::infinity());
  EXPECT_EQ(apart.welch_p, 0.0);
  // spread on one side only: df = n − 1 of that side; t = 1 / √(1/2 / 2) = 2 at df = 1, where
  // the Cauchy CDF gives p = 2 (1/2 − atan(2)/π)
  const PairComparison one_sided = ComparePair({1.0, 2.0}, {0.5, 0.5});
  EXPECT_NEAR(one_sided.welch_df, 1.0, 1e-12);
  EXPECT_NEAR(one_sided.welch_t, 2.0, 1e-12);
  EXPECT_NEAR(one_sided.welch_p, 1.0 - 2.0 * std::atan(2.0) / M_PI, 1e-12);
  // a single seed has no variance: no Welch test, but the permutation test still runs
  const PairComparison single = ComparePair({3.0}, {1.0, 2.0});
  EXPECT_FALSE(single.has_welch);
  EXPECT_TRUE(std::isnan(single.welch_p));
  EXPECT_DOUBLE_EQ(single.permutation_p_greater, 1.0 / 3.0);  // 3 of {1, 2, 3} is the largest
  EXPECT_THROW(ComparePair({}, {1.0}), Error);
}

}  // namespace
}  // namespace cher::coordinator
