#include "bench/bench_runs.h"

#include <stdlib.h>

#include <cmath>
#include <fstream>
#include <optional>
#include <regex>
#include <string>

#include "bench/child_process.h"
#include "common/util/check.h"
#include "common/util/csv.h"
#include "coordinator/train.h"

namespace cher::bench {

namespace fs = std::filesystem;
using cher::CsvTable;

ScratchDir::ScratchDir() {
  std::string pattern = (fs::temp_directory_path() / "cher-bench-runs-XXXXXX").string();
  CHER_THROW_UNLESS(::mkdtemp(pattern.data()) != nullptr, "cannot create a scratch folder");
  path_ = pattern;
}

ScratchDir::~ScratchDir() {
  std::error_code ignored;
  fs::remove_all(path_, ignored);
}

fs::path Train(const fs::path& parent, const std::string& env, int actors, int64_t steps,
               const std::vector<std::string>& sets) {
  std::vector<std::string> argv = {coordinator::ExecutableDirectory() + "/cher-coordinator",
                                   "train",
                                   "--env",
                                   env,
                                   "--algo",
                                   "cher",
                                   "--seed",
                                   "1",
                                   "--actors",
                                   std::to_string(actors),
                                   "--steps",
                                   std::to_string(steps),
                                   "--out",
                                   parent.string(),
                                   "--set",
                                   "learner.log_interval_s=0.25"};
  for (const std::string& set : sets) {
    argv.push_back("--set");
    argv.push_back(set);
  }
  fs::create_directories(parent);
  const std::string log = (parent / "coordinator.log").string();
  ChildSpec train;
  train.name = "train";
  train.argv = argv;
  train.log_path = log;
  const int code = Supervisor().Run(std::move(train));
  CHER_THROW_UNLESS(code == 0, "cher-coordinator train exited ", code, "; its output is in ", log);
  for (const auto& entry : fs::directory_iterator(parent)) {
    if (entry.is_directory() && fs::exists(entry.path() / "summary.json")) return entry.path();
  }
  CHER_THROW_UNLESS(false, "no finished run directory in ", parent.string());
}

namespace {

struct Progress {
  std::vector<double> steps, wall, updates;
};

Progress ReadProgress(const fs::path& run_dir) {
  const CsvTable table = CsvTable::Read((run_dir / "progress.csv").string());
  return {table.Numbers("steps"), table.Numbers("wall_s"), table.Numbers("updates_worker")};
}

RunRates Between(const Progress& p, std::optional<size_t> first, std::optional<size_t> last,
                 const fs::path& run_dir) {
  CHER_THROW_UNLESS(last && (!first || *last > *first), (run_dir / "progress.csv").string(),
                    " has too few rows to time the run");
  // no first row: from the learner's start, where every total is 0
  const double steps0 = first ? p.steps[*first] : 0.0;
  const double updates0 = first ? p.updates[*first] : 0.0;
  const double wall0 = first ? p.wall[*first] : 0.0;
  const double seconds = p.wall[*last] - wall0;
  return {(p.steps[*last] - steps0) / seconds, (p.updates[*last] - updates0) / seconds};
}

// The run's last row below the budget, where its training ends (bench_runs.h: why not the first
// row at it). A run that never reaches its budget stopped early: an error, not a figure.
std::optional<size_t> LastRowBelowBudget(const Progress& p, int64_t budget,
                                         const fs::path& run_dir) {
  std::optional<size_t> last;
  bool reached = false;
  for (size_t i = 0; i < p.steps.size(); ++i) {
    if (p.steps[i] < static_cast<double>(budget)) last = i;
    reached = reached || p.steps[i] >= static_cast<double>(budget);
  }
  CHER_THROW_UNLESS(reached, (run_dir / "progress.csv").string(), " never reaches the budget of ",
                    budget, " steps");
  return last;
}

}  // namespace

RunRates WholeRunRates(const fs::path& run_dir, int64_t budget) {
  const Progress p = ReadProgress(run_dir);
  return Between(p, std::nullopt, LastRowBelowBudget(p, budget, run_dir), run_dir);
}

RunRates WindowRates(const fs::path& run_dir, int64_t budget, double from_fraction) {
  const Progress p = ReadProgress(run_dir);
  std::optional<size_t> first;
  for (size_t i = 0; i < p.steps.size() && !first; ++i) {
    if (p.steps[i] >= from_fraction * static_cast<double>(budget)) first = i;
  }
  CHER_THROW_UNLESS(first, (run_dir / "progress.csv").string(), " never reaches ",
                    from_fraction * static_cast<double>(budget), " steps");
  return Between(p, first, LastRowBelowBudget(p, budget, run_dir), run_dir);
}

double ActingUsPerStep(const fs::path& run_dir) {
  const std::regex figure(R"(\(acting ([0-9.]+) us a step\))");
  double sum = 0.0;
  int actors = 0;
  for (const auto& entry : fs::directory_iterator(run_dir / "logs")) {
    if (entry.path().filename().string().rfind("actor-", 0) != 0) continue;
    std::ifstream in(entry.path());
    std::string line, last;
    // the last incarnation's exit line
    while (std::getline(in, line)) {
      std::smatch match;
      if (std::regex_search(line, match, figure)) last = match[1];
    }
    if (last.empty()) continue;
    sum += std::stod(last);
    ++actors;
  }
  CHER_THROW_UNLESS(actors > 0, "no actor log in ", (run_dir / "logs").string(),
                    " says what acting cost");
  return sum / actors;
}

ChunkCounts ChunkCountsOf(const fs::path& run_dir) {
  const CsvTable transport = CsvTable::Read((run_dir / "transport.csv").string());
  ChunkCounts counts;
  const auto add = [&transport](const char* column, int64_t* total) {
    for (double value : transport.Numbers(column)) {
      if (std::isfinite(value)) *total += static_cast<int64_t>(value);
    }
  };
  add("chunks", &counts.received);
  add("lost", &counts.lost);  // an inbox overflow of a chunk shows as a gap here too
  CHER_THROW_UNLESS(counts.received > 0, (run_dir / "transport.csv").string(), " counts no chunks");
  return counts;
}

}  // namespace cher::bench
