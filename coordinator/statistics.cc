#include "coordinator/statistics.h"

#include <algorithm>
#include <cmath>

#include "common/util/check.h"
#include "common/util/rng.h"

namespace cher::coordinator {
namespace {

double Mean(const std::vector<double>& v) {
  double sum = 0.0;
  for (double x : v) sum += x;
  return sum / static_cast<double>(v.size());
}

// The q-quantile with linear interpolation between order statistics (numpy's default).
double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double at = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<size_t>(std::floor(at));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

}  // namespace

double InterquartileMean(std::vector<double> values) {
  CHER_THROW_UNLESS(!values.empty(), "the interquartile mean of no values");
  std::sort(values.begin(), values.end());
  const size_t cut = values.size() / 4;
  return Mean(std::vector<double>(values.begin() + static_cast<std::ptrdiff_t>(cut),
                                  values.end() - static_cast<std::ptrdiff_t>(cut)));
}

SeedSummary SummarizeStrata(const std::vector<std::vector<double>>& strata, int resamples,
                            uint64_t seed) {
  CHER_THROW_UNLESS(!strata.empty() && resamples >= 1, "bootstrap needs strata and resamples");
  std::vector<double> pooled;
  for (const auto& s : strata) {
    CHER_THROW_UNLESS(!s.empty(), "a bootstrap stratum holds no value");
    pooled.insert(pooled.end(), s.begin(), s.end());
  }
  SeedSummary out;
  out.n = static_cast<int>(pooled.size());
  out.mean = Mean(pooled);
  out.iqm = InterquartileMean(pooled);
  Rng rng(seed, 0xb007);
  std::vector<double> iqms(static_cast<size_t>(resamples));
  std::vector<double> sample;
  for (double& iqm : iqms) {
    sample.clear();
    for (const auto& s : strata) {
      for (size_t k = 0; k < s.size(); ++k) sample.push_back(s[rng.Below(s.size())]);
    }
    iqm = InterquartileMean(sample);
  }
  out.ci_low = Quantile(iqms, 0.025);
  out.ci_high = Quantile(iqms, 0.975);
  return out;
}

SeedSummary SummarizeSeeds(const std::vector<double>& values, int resamples, uint64_t seed) {
  return SummarizeStrata({values}, resamples, seed);
}

}  // namespace cher::coordinator
