#pragma once
/// @file
/// Timing helpers shared by the benchmark suites: warm-up, calibrated repetitions, medians.

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <vector>

#include "bench/bench_row.h"

namespace cher::bench {

/// Stops the compiler from discarding a value a benchmark computes.
template <typename T>
inline void DoNotOptimize(const T& value) {
  asm volatile("" : : "r,m"(value) : "memory");
}

/// Seconds on steady_clock, or on this thread's CPU clock when `thread_cpu_time`.
inline double NowSeconds(bool thread_cpu_time) {
  if (thread_cpu_time) {
    timespec now{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
    return static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// The median seconds per call of `fn`: a warm-up of a tenth of the time budget (at least one
/// call), then options.repetitions timed runs of equal call counts, together lasting about
/// options.min_time_s, each timed with steady_clock (or the thread's CPU clock, see
/// BenchOptions::thread_cpu_time).
template <typename Fn>
double MedianSecondsPerCall(const BenchOptions& options, Fn&& fn) {
  const bool cpu = options.thread_cpu_time;
  const int repetitions = std::max(1, options.repetitions);
  // warm up, and learn how long one call takes
  const double warmup_s = std::max(0.02, 0.1 * options.min_time_s);
  int64_t warm_calls = 0;
  const double warm_start = NowSeconds(cpu);
  double elapsed = 0.0;
  do {
    fn();
    ++warm_calls;
    elapsed = NowSeconds(cpu) - warm_start;
  } while (elapsed < warmup_s);
  const double per_call = elapsed / static_cast<double>(warm_calls);
  const int64_t calls = std::max<int64_t>(
      1, static_cast<int64_t>(options.min_time_s / repetitions / std::max(per_call, 1e-9)));

  std::vector<double> seconds;
  for (int r = 0; r < repetitions; ++r) {
    const double start = NowSeconds(cpu);
    for (int64_t i = 0; i < calls; ++i) fn();
    seconds.push_back((NowSeconds(cpu) - start) / static_cast<double>(calls));
  }
  std::sort(seconds.begin(), seconds.end());
  const size_t n = seconds.size();
  return n % 2 == 1 ? seconds[n / 2] : 0.5 * (seconds[n / 2 - 1] + seconds[n / 2]);
}

}  // namespace cher::bench
