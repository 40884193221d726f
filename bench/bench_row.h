#pragma once
/// @file
/// One benchmark figure beside its reference, as `deploy/cher bench --csv` prints it
/// (DESIGN.md §4: benchmark,ours,reference,ratio,unit).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace cher::bench {

/// A figure's unit; decides which way the ratio goes. kPpm is a relative error in parts per
/// million (a cost: cher-bench prints six decimals, which would round an fp32 error of 1e-7 to
/// nothing as a plain fraction).
enum class Unit { kPerS, kUs, kMs, kS, kPct, kBytes, kCount, kPpm };

/// One row: our figure, and where one exists the reference measured in the same run.
struct BenchRow {
  std::string name;  ///< says shape and batch, e.g. "critic_fwd_bwd_adam_b128"
  double ours = 0.0;
  std::optional<double> reference;
  Unit unit = Unit::kPerS;
};

/// Options every suite receives.
struct BenchOptions {
  double min_time_s = 1.0;  ///< least time to spend timing each figure
  int repetitions = 5;      ///< timed repetitions; the median is reported
  /// Time with the calling thread's CPU clock instead of steady_clock: on a shared machine it
  /// leaves out the time other processes held the core. Single-threaded figures only.
  bool thread_cpu_time = false;
  /// e2e: environment steps per training run (0: the suite's default).
  int64_t run_steps = 0;
  /// e2e: which runs to make (kPrecision: the 2-actor runs at bf16 beside fp32).
  enum class E2ePart { kAll, kActors, kThreads, kPrecision };
  E2ePart e2e_part = E2ePart::kAll;
  /// learner: the nn thread counts to time, increasing (`--learner-threads`, checked against the
  /// affinity mask when read). The default's 2 is left out on a 1-CPU mask.
  std::vector<int> learner_threads = {1, 2};
};

/// `--learner-threads`' list, e.g. "1,2,4,8": distinct counts from 1 to `cpus` (the affinity
/// mask's CPUs; more threads than CPUs would time the scheduler, not the updates), returned in
/// increasing order. Throws std::invalid_argument saying what is wrong with `text`.
std::vector<int> ParseThreadCounts(const std::string& text, int cpus);

/// A suite: measures its figures and returns their rows (progress goes to standard error).
using SuiteFunction = std::vector<BenchRow> (*)(const BenchOptions&);

/// Unit name as in the CSV: per_s, us, ms, s, pct, bytes, count, ppm.
const char* UnitName(Unit unit);

/// How many times better ours is: ours/reference for rates, reference/ours for times and costs;
/// empty without a reference.
std::optional<double> Ratio(const BenchRow& row);

}  // namespace cher::bench
