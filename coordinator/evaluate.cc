#include "coordinator/evaluate.h"

#include <sched.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "common/config/run_config.h"
#include "common/config/run_identity.h"
#include "common/rl/policy_file.h"
#include "common/util/check.h"
#include "common/util/supervisor.h"
#include "coordinator/run_files.h"
#include "coordinator/train.h"

namespace cher::coordinator {
namespace fs = std::filesystem;

namespace {

// the run ids a sweep directory's runs.json binds its points to (empty when it is no sweep's)
std::optional<std::set<std::string>> SweepRunIds(const fs::path& dir) {
  const fs::path bound = dir / "runs.json";
  if (!fs::exists(dir / "sweep.toml") || !fs::exists(bound)) return std::nullopt;
  std::ifstream in(bound);
  nlohmann::json runs;
  try {
    runs = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    CHER_THROW_UNLESS(false, bound.string(), " cannot be read: ", e.what());
  }
  std::set<std::string> ids;
  for (const auto& [point, id] : runs.items()) {
    if (id.is_string()) ids.insert(id.get<std::string>());
  }
  return ids;
}

// why `run_dir` cannot be evaluated, or "" when it can
std::string Refusal(const std::string& run_dir, const std::optional<std::set<std::string>>& sweep) {
  config::RunConfig config;
  try {
    config = config::LoadRunConfig((fs::path(run_dir) / "config.toml").string());
  } catch (const std::exception& e) {
    return std::string("its config.toml cannot be read: ") + e.what();
  }
  if (sweep && !sweep->contains(config.run.run_id)) {
    return "run " + config.run.run_id + " is not one of this sweep's (runs.json does not bind it)";
  }
  if (!fs::exists(fs::path(run_dir) / "summary.json")) {
    return "unfinished (no summary.json): a run is evaluated once it finishes";
  }
  const fs::path policy = fs::path(run_dir) / rl::kPolicyFileName;
  if (!fs::exists(policy)) {
    return std::string("keeps no policy (no ") + rl::kPolicyFileName +
           "; a run finished before policies were kept gets one with cher-learner "
           "--write-policy RUN_DIR)";
  }
  try {
    const rl::PolicyFile kept = rl::ReadPolicyFile(policy.string());
    if (kept.run_id != config.run.run_id || kept.identity_hash != config::IdentityHash(config)) {
      return policy.string() + " is the policy of run " + kept.run_id +
             " under other settings, not this run's";
    }
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

int Cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) return 1;
  return std::max(1, CPU_COUNT(&set));
}

}  // namespace

std::vector<std::string> RunsToEvaluate(const std::string& dir) {
  CHER_THROW_UNLESS(fs::is_directory(dir), "'", dir, "' is not a directory");
  const std::vector<std::string> runs = FindRunDirs(dir);
  CHER_THROW_UNLESS(!runs.empty(), "'", dir,
                    "' holds no run (no config.toml in it or its subdirectories)");
  const auto sweep = IsRunDir(dir) ? std::nullopt : SweepRunIds(dir);
  std::string refused;
  for (const std::string& run : runs) {
    const std::string why = Refusal(run, sweep);
    if (!why.empty()) refused += "\n  " + run + ": " + why;
  }
  CHER_THROW_UNLESS(refused.empty(), "nothing evaluated; refused:", refused);
  return runs;
}

int EvaluateRuns(const EvaluateOptions& options, std::ostream& out, std::ostream& err) {
  std::vector<std::string> runs;
  try {
    runs = RunsToEvaluate(options.dir);
  } catch (const std::exception& e) {
    err << "cher: evaluate: " << e.what() << "\n";
    return 2;
  }
  const fs::path bin =
      options.bin_dir.empty() ? fs::path(ExecutableDirectory()) : fs::path(options.bin_dir);
  const std::string actor = (bin / "cher-actor").string();
  const int jobs = options.jobs > 0 ? options.jobs : Cpus();
  Supervisor supervisor;
  size_t next = 0;
  int running = 0, failed = 0;
  auto start = [&](const std::string& run) {
    const config::RunConfig config =
        config::LoadRunConfig((fs::path(run) / "config.toml").string());
    const int episodes = options.episodes > 0      ? options.episodes
                         : config.task.has_success ? kFinalEvalEpisodes
                                                   : kFinalEvalEpisodesTraffic;
    fs::create_directories(fs::path(run) / "logs");
    ChildSpec spec;
    spec.name = run;
    spec.argv = {actor,
                 "--final-eval",
                 (fs::path(run) / rl::kPolicyFileName).string(),
                 "--episodes",
                 std::to_string(episodes),
                 "--final-out",
                 (fs::path(run) / "final_eval.csv").string()};
    spec.log_path = (fs::path(run) / "logs" / "final_eval.log").string();
    spec.unblocks_stop_signals = true;
    supervisor.Start(spec);
    out << "cher: evaluate: " << config.run.run_id << ": " << episodes << " episodes per target\n"
        << std::flush;
    ++running;
  };
  while (next < runs.size() || running > 0) {
    while (running < jobs && next < runs.size()) start(runs[next++]);
    for (const ChildEvent& event : supervisor.Poll()) {
      const ChildStatus& s = supervisor.status(event.name);
      if (s.state == ChildState::kRunning) continue;
      --running;
      if (s.state == ChildState::kFinished) {
        out << "cher: evaluate: " << event.name << "/final_eval.csv written\n" << std::flush;
      } else {
        ++failed;
        err << "cher: evaluate: " << event.name << ": " << s.last_exit_text << "; see "
            << event.name << "/logs/final_eval.log\n";
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return failed == 0 ? 0 : 1;
}

}  // namespace cher::coordinator
