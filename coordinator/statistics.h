#pragma once
/// @file
/// Statistics over seeds for sweep reports, in the manner of Agarwal et al. (2021, "Deep RL at
/// the edge of the statistical precipice"): the mean, the interquartile mean (IQM) and a 95 %
/// stratified-bootstrap confidence interval.

#include <cstdint>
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
/// the stratified bootstrap is the plain one. @pre !values.empty().
SeedSummary SummarizeSeeds(const std::vector<double>& values, int resamples = 2000,
                           uint64_t seed = 1);

/// The stratified bootstrap over several tasks' seeds: each resample draws, per stratum, as many
/// seeds as it has (with replacement), pools them and takes the IQM. @pre every stratum non-empty.
SeedSummary SummarizeStrata(const std::vector<std::vector<double>>& strata, int resamples = 2000,
                            uint64_t seed = 1);

}  // namespace cher::coordinator
