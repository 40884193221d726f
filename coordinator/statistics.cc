#include "coordinator/statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/util/check.h"
#include "common/util/rng.h"

namespace cher::coordinator {
namespace {

// The mean; for identical values exactly that value (summing three 0.1s and dividing by 3 is
// 0.1 + 1 ulp), so that such a sample has a variance of exactly 0 and equals another like it.
double Mean(const std::vector<double>& v) {
  if (std::all_of(v.begin(), v.end(), [&](double x) { return x == v.front(); })) return v.front();
  double sum = 0.0;
  for (double x : v) sum += x;
  return sum / static_cast<double>(v.size());
}

// The unbiased sample variance (divisor n − 1). @pre v.size() ≥ 2.
double SampleVariance(const std::vector<double>& v) {
  const double mean = Mean(v);
  double sum = 0.0;
  for (double x : v) sum += (x - mean) * (x - mean);
  return sum / static_cast<double>(v.size() - 1);
}

// The q-quantile with linear interpolation between order statistics (numpy's default).
double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double at = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<size_t>(std::floor(at));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// The regularized incomplete beta function I_x(a, b), with y = 1 − x passed in so that a caller
// can form it without cancellation. The continued fraction
//   I_x(a, b) = x^a y^b / (a B(a, b)) · 1 / (1 + d₁ / (1 + d₂ / (1 + …))),  where
//   d₂ₘ₊₁ = −(a + m)(a + b + m) x / ((a + 2m)(a + 2m + 1)),
//   d₂ₘ = m (b − m) x / ((a + 2m − 1)(a + 2m)),
// converges fast for x < (a + 1) / (a + b + 2); beyond, I_x(a, b) = 1 − I_y(b, a).
double IncompleteBeta(double a, double b, double x, double y) {
  if (x <= 0.0) return 0.0;
  if (y <= 0.0) return 1.0;
  if (x > (a + 1.0) / (a + b + 2.0)) return 1.0 - IncompleteBeta(b, a, y, x);
  const double log_front =
      a * std::log(x) + b * std::log(y) - (std::lgamma(a) + std::lgamma(b) - std::lgamma(a + b));
  // modified Lentz: f is the fraction so far, c and d its running numerator and denominator
  // ratios; `tiny` keeps a zero from stopping the recurrence
  constexpr double kTiny = 1e-300;
  double f = kTiny;
  double c = kTiny;
  double d = 0.0;
  const auto fold = [&](double numerator) {
    d = 1.0 + numerator * d;
    d = 1.0 / (std::abs(d) < kTiny ? kTiny : d);
    c = 1.0 + numerator / c;
    if (std::abs(c) < kTiny) c = kTiny;
    f *= c * d;
    return std::abs(c * d - 1.0) < 1e-15;
  };
  fold(1.0);
  for (int m = 0; m < 1000; ++m) {
    if (m > 0 && fold(m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m)))) break;
    if (fold(-(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1)))) break;
  }
  return std::exp(log_front) * f / a;
}

// P(|T| ≥ |t|) for Student's t with df degrees of freedom: I_x(df/2, 1/2) at x = df / (df + t²),
// computed directly so that small p-values keep their digits.
double TwoSidedTP(double t, double df) {
  if (std::isinf(t)) return 0.0;
  const double t2 = t * t;
  return IncompleteBeta(0.5 * df, 0.5, df / (df + t2), t2 / (df + t2));
}

// The counts behind a permutation p-value, each split given by the sum of its group-A values.
class SplitTally {
 public:
  SplitTally(const std::vector<double>& a, const std::vector<double>& b)
      : na_(static_cast<double>(a.size())), nb_(static_cast<double>(b.size())) {
    double scale = 0.0;
    for (double v : a) {
      sum_a_ += v;
      scale = std::max(scale, std::abs(v));
    }
    for (double v : b) {
      total_ += v;
      scale = std::max(scale, std::abs(v));
    }
    total_ += sum_a_;
    // differences that are equal on paper differ in their last bits when summed in another
    // order; this much of the largest |value| counts as a tie
    tol_ = 1e-9 * scale;
    observed_ = Difference(sum_a_);
  }

  // Counts the split whose group A sums to `sum_a`.
  void Add(double sum_a) {
    const double diff = Difference(sum_a);
    ++splits;
    if (std::abs(diff) >= std::abs(observed_) - tol_) ++as_extreme;
    if (diff >= observed_ - tol_) ++as_large;
  }

  int64_t splits = 0;      // splits counted
  int64_t as_extreme = 0;  // those with |difference| ≥ the observed |difference|
  int64_t as_large = 0;    // those with difference ≥ the observed difference

 private:
  double Difference(double sum_a) const { return sum_a / na_ - (total_ - sum_a) / nb_; }

  double na_ = 0.0;
  double nb_ = 0.0;
  double sum_a_ = 0.0;
  double total_ = 0.0;
  double tol_ = 0.0;
  double observed_ = 0.0;
};

std::vector<double> Pooled(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> pooled = a;
  pooled.insert(pooled.end(), b.begin(), b.end());
  return pooled;
}

// Every split of a ∪ b into groups of |a| and |b| values, each once (the observed one first).
SplitTally ExactPermutation(const std::vector<double>& a, const std::vector<double>& b) {
  const std::vector<double> pooled = Pooled(a, b);
  const size_t na = a.size();
  const size_t n = pooled.size();
  SplitTally tally(a, b);
  // walk the index sets {i₀ < i₁ < …} in lexicographic order
  std::vector<size_t> pick(na);
  for (size_t k = 0; k < na; ++k) pick[k] = k;
  while (true) {
    double sum = 0.0;
    for (size_t i : pick) sum += pooled[i];
    tally.Add(sum);
    // advance the last index that can still move, and reset those after it
    size_t k = na;
    while (k > 0 && pick[k - 1] == n - na + (k - 1)) --k;
    if (k == 0) break;
    ++pick[k - 1];
    for (size_t j = k; j < na; ++j) pick[j] = pick[j - 1] + 1;
  }
  return tally;
}

// The observed split and `draws` random ones (partial Fisher–Yates shuffles of the pooled
// values); counting the observed one keeps a p-value from being 0.
SplitTally RandomPermutation(const std::vector<double>& a, const std::vector<double>& b, int draws,
                             uint64_t seed) {
  std::vector<double> pooled = Pooled(a, b);
  const size_t na = a.size();
  const size_t n = pooled.size();
  SplitTally tally(a, b);
  double observed_sum = 0.0;
  for (double v : a) observed_sum += v;
  tally.Add(observed_sum);
  Rng rng(seed, 0x5e11);
  for (int draw = 0; draw < draws; ++draw) {
    double sum = 0.0;
    for (size_t k = 0; k < na; ++k) {
      std::swap(pooled[k], pooled[k + rng.Below(n - k)]);
      sum += pooled[k];
    }
    tally.Add(sum);
  }
  return tally;
}

// P(X > Y) + 0.5 P(X = Y) over all pairs of x and y.
double ProbabilityOfImprovement(const std::vector<double>& x, const std::vector<double>& y) {
  double wins = 0.0;
  for (double xi : x) {
    for (double yj : y) wins += xi > yj ? 1.0 : (xi == yj ? 0.5 : 0.0);
  }
  return wins / (static_cast<double>(x.size()) * static_cast<double>(y.size()));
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

SeedInterval SummarizeSeedInterval(const std::vector<double>& values, int resamples,
                                   uint64_t seed) {
  const SeedSummary boot = SummarizeSeeds(values, resamples, seed);
  SeedInterval out;
  out.values = values;
  out.n = boot.n;
  out.mean = boot.mean;
  out.iqm = boot.iqm;
  out.iqm_bootstrap_low = boot.ci_low;
  out.iqm_bootstrap_high = boot.ci_high;
  const int n = out.n;
  if (n == 1) {
    out.method = "no interval (n = 1)";
    return out;
  }
  out.has_interval = true;
  if (n <= 4) {
    // the median lies outside [min, max] only when all n values fall below it or all above it,
    // each with probability 0.5ⁿ; a t-interval at n ≤ 4 would lean wholly on normality
    const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
    out.low = *lo;
    out.high = *hi;
    out.coverage = 1.0 - 2.0 * std::pow(0.5, n);
    out.covers = "the population median";
    out.method = internal::Concat("range (n = ", n, ")");
    return out;
  }
  const double half = StudentTQuantile(0.975, n - 1) * std::sqrt(SampleVariance(values) / n);
  out.low = out.mean - half;
  out.high = out.mean + half;
  out.coverage = 0.95;
  out.covers = "the population mean";
  out.method = internal::Concat("95 % t-interval of the mean (n = ", n, ")");
  return out;
}

PairComparison ComparePair(const std::vector<double>& a, const std::vector<double>& b,
                           int resamples, int random_splits, uint64_t seed) {
  CHER_THROW_UNLESS(!a.empty() && !b.empty(), "a comparison needs seeds on both sides, got ",
                    a.size(), " and ", b.size());
  CHER_THROW_UNLESS(resamples >= 1 && random_splits >= 1,
                    "a comparison needs resamples and random splits, got ", resamples, " and ",
                    random_splits);
  PairComparison out;
  out.n_a = static_cast<int>(a.size());
  out.n_b = static_cast<int>(b.size());
  out.mean_a = Mean(a);
  out.mean_b = Mean(b);
  out.mean_difference = out.mean_a - out.mean_b;

  // Welch's t; a single seed on either side has no variance to speak of
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.welch_t = out.welch_df = out.welch_p = nan;
  if (out.n_a >= 2 && out.n_b >= 2) {
    out.has_welch = true;
    const double va = SampleVariance(a) / out.n_a;
    const double vb = SampleVariance(b) / out.n_b;
    if (va + vb == 0.0) {
      // no noise at all: the means are either the same or certainly different
      const bool same = out.mean_difference == 0.0;
      out.welch_t =
          same ? 0.0 : std::copysign(std::numeric_limits<double>::infinity(), out.mean_difference);
      out.welch_df = out.n_a + out.n_b - 2;
      out.welch_p = same ? 1.0 : 0.0;
    } else {
      out.welch_t = out.mean_difference / std::sqrt(va + vb);
      out.welch_df = (va + vb) * (va + vb) / (va * va / (out.n_a - 1) + vb * vb / (out.n_b - 1));
      out.welch_p = TwoSidedTP(out.welch_t, out.welch_df);
    }
  }

  // the permutation test: exact up to 10 seeds a side, else random splits
  const bool exact = a.size() <= 10 && b.size() <= 10;
  const SplitTally count =
      exact ? ExactPermutation(a, b) : RandomPermutation(a, b, random_splits, seed);
  out.permutation_p = static_cast<double>(count.as_extreme) / static_cast<double>(count.splits);
  out.permutation_p_greater =
      static_cast<double>(count.as_large) / static_cast<double>(count.splits);
  out.permutation_splits = count.splits;
  out.permutation_method =
      exact ? internal::Concat("exact permutation (all ", count.splits, " splits)")
            : internal::Concat("Monte Carlo permutation (", random_splits,
                               " random splits and the observed one)");

  // the probability of improvement, its bootstrap resampling each side on its own
  out.probability_of_improvement = ProbabilityOfImprovement(a, b);
  Rng rng(seed, 0x1a7e);
  std::vector<double> pois(static_cast<size_t>(resamples));
  std::vector<double> ra(a.size()), rb(b.size());
  for (double& poi : pois) {
    for (double& v : ra) v = a[rng.Below(a.size())];
    for (double& v : rb) v = b[rng.Below(b.size())];
    poi = ProbabilityOfImprovement(ra, rb);
  }
  out.probability_of_improvement_low = Quantile(pois, 0.025);
  out.probability_of_improvement_high = Quantile(pois, 0.975);
  out.probability_of_improvement_method =
      internal::Concat("95 % percentile bootstrap (", resamples, " resamples)");
  return out;
}

double StudentTCdf(double t, double df) {
  CHER_THROW_UNLESS(df > 0.0, "Student's t needs positive degrees of freedom, got ", df);
  const double tail = 0.5 * TwoSidedTP(t, df);
  return t > 0.0 ? 1.0 - tail : tail;
}

double StudentTQuantile(double p, double df) {
  CHER_THROW_UNLESS(p > 0.0 && p < 1.0 && df > 0.0,
                    "a t quantile needs 0 < p < 1 and df > 0, got p = ", p, ", df = ", df);
  if (p < 0.5) return -StudentTQuantile(1.0 - p, df);
  // bracket the quantile in [0, hi], then halve the bracket to the last bit
  double lo = 0.0;
  double hi = 1.0;
  while (StudentTCdf(hi, df) < p) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-15 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (StudentTCdf(mid, df) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace cher::coordinator
