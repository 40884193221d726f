#pragma once
/// @file
/// Statistics over seeds for sweep reports, in the manner of Agarwal et al. (2021, "Deep RL at
/// the edge of the statistical precipice"): the mean, the interquartile mean (IQM) and its
/// stratified-bootstrap interval; an interval per configuration whose coverage is honest for its
/// number of seeds; and pairwise comparisons (Welch's t, an exact permutation test, the
/// probability of improvement). Everything is plain doubles and strings; tables are drawn
/// elsewhere.

#include <cstdint>
#include <string>
#include <vector>

namespace cher::coordinator {

/// The interquartile mean: the mean after removing ⌊n/4⌋ values from each end of the sorted
/// values (scipy's trim_mean(x, 0.25)); the plain mean for n < 4. @pre !values.empty().
double InterquartileMean(std::vector<double> values);

/// One measure over the seeds of one configuration.
struct SeedSummary {
  int n = 0;
  double mean = 0.0;
  double iqm = 0.0;
  double ci_low = 0.0;   ///< 2.5 % percentile of the bootstrapped IQM
  double ci_high = 0.0;  ///< 97.5 % percentile of the bootstrapped IQM
};

/// Summarises `values` (one per seed). The interval resamples the seeds with replacement
/// `resamples` times, seeded by `seed` so a report is reproducible; with a single task, as here,
/// the stratified bootstrap is the plain one. At n ≤ 4 its percentiles are the seeds' minimum
/// and maximum, far from 95 % coverage: prefer SummarizeSeedInterval() for a labelled interval.
/// @pre !values.empty().
SeedSummary SummarizeSeeds(const std::vector<double>& values, int resamples = 2000,
                           uint64_t seed = 1);

/// The stratified bootstrap over several tasks' seeds: each resample draws, per stratum, as many
/// seeds as it has (with replacement), pools them and takes the IQM. @pre every stratum non-empty.
SeedSummary SummarizeStrata(const std::vector<std::vector<double>>& strata, int resamples = 2000,
                            uint64_t seed = 1);

/// One configuration's seeds with an interval that names its method and states its coverage.
struct SeedInterval {
  std::vector<double> values;       ///< the per-seed values, in the order given
  int n = 0;                        ///< the number of seeds
  double mean = 0.0;                ///< the mean over the seeds
  double iqm = 0.0;                 ///< the interquartile mean over the seeds
  double iqm_bootstrap_low = 0.0;   ///< 2.5 % percentile of the bootstrapped IQM (SummarizeSeeds)
  double iqm_bootstrap_high = 0.0;  ///< 97.5 % percentile of the bootstrapped IQM
  bool has_interval = false;        ///< false at n = 1: one seed gives no interval
  double low = 0.0;                 ///< the interval's lower end (when has_interval)
  double high = 0.0;                ///< the interval's upper end (when has_interval)
  /// The probability that the interval covers `covers`: 1 − 2·0.5ⁿ for the range (exact for
  /// continuous iid values), 0.95 for the t-interval (exact for normal values); 0 at n = 1.
  double coverage = 0.0;
  std::string covers;  ///< what it covers: "the population median" or "the population mean"
  /// "no interval (n = 1)", "range (n = 3)" for 2 ≤ n ≤ 4, "95 % t-interval of the mean (n = 7)"
  /// for n ≥ 5. A range is never called 95 %.
  std::string method;
};

/// Summarises one configuration's per-seed `values`: for n = 1 no interval; for 2 ≤ n ≤ 4 the
/// range [min, max]; for n ≥ 5 the 95 % Student-t interval of the mean. `resamples` and `seed`
/// drive the IQM's bootstrap as in SummarizeSeeds(). @pre !values.empty().
SeedInterval SummarizeSeedInterval(const std::vector<double>& values, int resamples = 2000,
                                   uint64_t seed = 1);

/// The comparison of configuration A's seeds (x) with configuration B's (y) on one task and
/// measure.
struct PairComparison {
  int n_a = 0;                   ///< the number of A's seeds
  int n_b = 0;                   ///< the number of B's seeds
  double mean_a = 0.0;           ///< the mean of A's seeds
  double mean_b = 0.0;           ///< the mean of B's seeds
  double mean_difference = 0.0;  ///< mean(A) − mean(B)

  /// False when a side has a single seed, which gives no variance: the welch_* fields are NaN.
  bool has_welch = false;
  /// Welch's t = (mean(A) − mean(B)) / √(s²_A/n_A + s²_B/n_B). When both variances are zero it
  /// (each side's seeds identical) is 0 for equal means and ±∞ otherwise.
  double welch_t = 0.0;
  /// The Welch–Satterthwaite degrees of freedom; n_A + n_B − 2 when both variances are zero.
  double welch_df = 0.0;
  /// The two-sided p-value of Welch's t. When both variances are zero there is no noise to test
  /// against: 1 for equal means, 0 for different ones.
  double welch_p = 0.0;

  /// The two-sided permutation p-value of the difference of means: the share of splits of the
  /// pooled seeds into groups of n_A and n_B whose |difference| reaches the observed one, the
  /// observed split included.
  double permutation_p = 0.0;
  /// The one-sided permutation p-value for A > B: the share of splits whose difference reaches
  /// the observed one.
  double permutation_p_greater = 0.0;
  /// The number of splits the p-values count: C(n_A + n_B, n_A) when exact, else the random
  /// splits plus the observed one.
  int64_t permutation_splits = 0;
  /// "exact permutation (all 20 splits)" when n_A ≤ 10 and n_B ≤ 10, else
  /// "Monte Carlo permutation (10000 random splits and the observed one)".
  std::string permutation_method;

  /// rliable's probability of improvement P(X > Y): the mean over all pairs (i, j) of
  /// [x_i > y_j] + 0.5·[x_i = y_j].
  double probability_of_improvement = 0.0;
  double probability_of_improvement_low = 0.0;   ///< 2.5 % percentile of its bootstrap
  double probability_of_improvement_high = 0.0;  ///< 97.5 % percentile of its bootstrap
  /// "95 % percentile bootstrap (2000 resamples)": x and y are resampled independently.
  std::string probability_of_improvement_method;
};

/// Compares configuration A's per-seed values `a` with B's `b`. The permutation test enumerates
/// every split when both sides hold at most 10 seeds, else draws `random_splits` random ones;
/// the probability of improvement's bootstrap draws `resamples`. Both are seeded by `seed`, so a
/// report is reproducible. @pre !a.empty() && !b.empty(), resamples ≥ 1, random_splits ≥ 1.
PairComparison ComparePair(const std::vector<double>& a, const std::vector<double>& b,
                           int resamples = 2000, int random_splits = 10000, uint64_t seed = 1);

/// The Student-t distribution's CDF P(T ≤ t) with `df` degrees of freedom (real-valued), via the
/// regularized incomplete beta function. @pre df > 0.
double StudentTCdf(double t, double df);

/// The t with StudentTCdf(t, df) = p, by bisection. @pre 0 < p < 1, df > 0.
double StudentTQuantile(double p, double df);

}  // namespace cher::coordinator
