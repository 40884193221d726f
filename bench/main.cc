// cher-bench: runs benchmark suites and prints their rows as a table or as CSV (DESIGN.md §4).
#include <malloc.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "bench/bench_row.h"
#include "bench/suites.h"
#include "cher/build_info.h"
#include "common/nn/kernels.h"
#include "common/util/process.h"
#include "common/util/thread_pool.h"

namespace cher::bench {
namespace {

struct Suite {
  const char* name;
  SuiteFunction run;
  bool in_all = true;  // lan needs hosts that `all`'s private namespace does not have
};

// Every suite, in the order `all` runs them. Adding a suite: one line here.
constexpr Suite kSuites[] = {
    {"nn", &RunNnSuite},
    {"learner", &RunLearnerSuite},
    {"precision", &RunPrecisionSuite},
    {"envs", &RunEnvsSuite},
    {"transport", &RunTransportSuite},
    {"codec", &RunCodecSuite},
    {"e2e", &RunE2eSuite},
    {"lan", &RunLanSuite, /*in_all=*/false},
};

void Usage(std::FILE* out) {
  std::fprintf(
      out,
      "usage: cher-bench SUITE [--csv] [--min-time SECONDS] [--repetitions N] [--cpu-time]\n"
      "                  [--run-steps N] [--e2e-part actors|threads|precision]\n"
      "                  [--learner-threads LIST]\n"
      "  SUITE          all, or one of:");
  for (const Suite& suite : kSuites) std::fprintf(out, " %s", suite.name);
  std::fprintf(
      out,
      "\n  --csv          only CSV on standard output "
      "(benchmark,ours,reference,ratio,unit)\n"
      "  --min-time S   least seconds spent timing each figure (default 1)\n"
      "  --repetitions  timed repetitions per figure; the median is reported "
      "(default 5)\n"
      "  --cpu-time     time with the thread's CPU clock instead of steady_clock, which\n"
      "                 leaves out time other processes held the core (shared machines)\n"
      "  --run-steps N  e2e: environment steps per training run (default 6000)\n"
      "  --e2e-part P   e2e: only the runs at 1, 2 and 4 actors (actors), only those at\n"
      "                 1 and 2 learner threads (threads) or only those at bf16 and fp32\n"
      "                 (precision); all three by default\n"
      "  --learner-threads LIST\n"
      "                 learner: the nn thread counts to time, e.g. 1,2,4,8 (default 1,2), each\n"
      "                 at most the affinity mask's CPUs; beside 1, each count N gives a\n"
      "                 threads_speedup row (where more threads stop paying: learner.threads'\n"
      "                 cap for auto)\n"
      "transport and e2e talk LCM between processes: they need a multicast route, and are\n"
      "best run in a private network namespace (bench/run does: tests/netns_run.sh); lan\n"
      "runs across the hosts of tests/net_hosts.sh (bench/run does; `all` leaves it out)\n");
}

[[noreturn]] void BadArguments(const std::string& reason) {
  std::fprintf(stderr, "cher-bench: %s (try --help)\n", reason.c_str());
  std::exit(2);
}

// A plain decimal with about six significant digits and no exponent.
std::string Decimal(double value) {
  const double magnitude = value < 0 ? -value : value;
  int decimals = 6;
  for (double limit = 1.0; decimals > 0 && magnitude >= limit; limit *= 10) --decimals;
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  return buffer;
}

void PrintCsv(const std::vector<BenchRow>& rows) {
  std::printf("benchmark,ours,reference,ratio,unit\n");
  for (const BenchRow& row : rows) {
    const std::optional<double> ratio = Ratio(row);
    std::printf("%s,%s,%s,%s,%s\n", row.name.c_str(), Decimal(row.ours).c_str(),
                row.reference ? Decimal(*row.reference).c_str() : "",
                ratio ? Decimal(*ratio).c_str() : "", UnitName(row.unit));
  }
}

void PrintTable(const std::vector<BenchRow>& rows) {
  int width = 40;  // the names' column: at least 40, as wide as the longest name
  for (const BenchRow& row : rows) width = std::max(width, static_cast<int>(row.name.size()));
  std::printf("%-*s %14s %14s %8s  %s\n", width, "benchmark", "ours", "reference", "ratio", "unit");
  for (const BenchRow& row : rows) {
    const std::optional<double> ratio = Ratio(row);
    std::printf("%-*s %14s %14s %8s  %s\n", width, row.name.c_str(), Decimal(row.ours).c_str(),
                row.reference ? Decimal(*row.reference).c_str() : "-",
                ratio ? Decimal(*ratio).c_str() : "-", UnitName(row.unit));
  }
}

int Main(int argc, char** argv) {
  std::vector<const Suite*> selected;
  bool csv = false;
  BenchOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    auto value = [&](const char* flag) -> std::string {
      if (i + 1 >= argc) BadArguments(std::string(flag) + " needs a value");
      return argv[++i];
    };
    if (arg == "--help" || arg == "-h") {
      Usage(stdout);
      return 0;
    } else if (arg == "--csv") {
      csv = true;
    } else if (arg == "--cpu-time") {
      options.thread_cpu_time = true;
    } else if (arg == "--min-time") {
      const std::string text = value("--min-time");
      char* end = nullptr;
      options.min_time_s = std::strtod(text.c_str(), &end);
      if (*end != '\0' || !(options.min_time_s > 0)) {
        BadArguments("--min-time needs a positive number of seconds, got '" + text + "'");
      }
    } else if (arg == "--repetitions") {
      const std::string text = value("--repetitions");
      char* end = nullptr;
      const long n = std::strtol(text.c_str(), &end, 10);
      if (*end != '\0' || n < 1 || n > 1000) {
        BadArguments("--repetitions needs an integer from 1 to 1000, got '" + text + "'");
      }
      options.repetitions = static_cast<int>(n);
    } else if (arg == "--run-steps") {
      const std::string text = value("--run-steps");
      char* end = nullptr;
      options.run_steps = std::strtoll(text.c_str(), &end, 10);
      if (*end != '\0' || options.run_steps < 1000) {
        BadArguments("--run-steps needs an integer of at least 1000, got '" + text + "'");
      }
    } else if (arg == "--e2e-part") {
      const std::string text = value("--e2e-part");
      if (text == "actors") {
        options.e2e_part = BenchOptions::E2ePart::kActors;
      } else if (text == "threads") {
        options.e2e_part = BenchOptions::E2ePart::kThreads;
      } else if (text == "precision") {
        options.e2e_part = BenchOptions::E2ePart::kPrecision;
      } else {
        BadArguments("--e2e-part takes actors, threads or precision, got '" + text + "'");
      }
    } else if (arg == "--learner-threads") {
      try {
        options.learner_threads = ParseThreadCounts(value("--learner-threads"), AvailableCpus());
      } catch (const std::invalid_argument& e) {
        BadArguments(e.what());
      }
    } else if (!arg.empty() && arg[0] == '-') {
      BadArguments("unknown option '" + std::string(arg) + "'");
    } else if (arg == "all") {
      for (const Suite& suite : kSuites) {
        if (suite.in_all) selected.push_back(&suite);
      }
    } else {
      const Suite* found = nullptr;
      for (const Suite& suite : kSuites) {
        if (arg == suite.name) found = &suite;
      }
      if (found == nullptr) {
        std::string known;
        for (const Suite& suite : kSuites) known += std::string(" ") + suite.name;
        BadArguments("unknown suite '" + std::string(arg) + "'; known: all" + known);
      }
      selected.push_back(found);
    }
  }
  if (selected.empty()) BadArguments("name a suite");

  // glibc hands freed memory above the trim threshold back to the OS and serves large blocks
  // with mmap, so code that allocates and frees scratch per call pays page faults every time
  // (DESIGN.md §8: 3× at batch 256). The nn core allocates nothing per call; this keeps suites
  // of code that does allocate from measuring the allocator instead.
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  mallopt(M_MMAP_THRESHOLD, 512 << 20);

  std::fprintf(stderr,
               "cher-bench: arch %s (flags '%s'), %s, %s build, nn kernels %s, %d CPU(s) in the "
               "affinity mask, one nn thread unless a row says `_<N>threads`, "
               "min-time %.2f s, %d repetitions, medians of %s\n",
               build_info::kArch, build_info::kArchFlags, build_info::kCompiler,
               build_info::kBuildType, nn::internal::KernelVariant(), AvailableCpus(),
               options.min_time_s, options.repetitions,
               options.thread_cpu_time ? "thread CPU time" : "steady_clock wall time");
  std::vector<BenchRow> rows;
  for (const Suite* suite : selected) {
    std::vector<BenchRow> suite_rows = suite->run(options);
    rows.insert(rows.end(), suite_rows.begin(), suite_rows.end());
  }
  if (csv) {
    PrintCsv(rows);
  } else {
    PrintTable(rows);
  }
  return 0;
}

}  // namespace
}  // namespace cher::bench

int main(int argc, char** argv) {
  try {
    return cher::bench::Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cher-bench: %s\n", e.what());
    return cher::kExitFailure;
  }
}
