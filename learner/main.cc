// cher-learner: the learner process of one run (see learner/learner_process.h).
#include <cstdio>
#include <exception>
#include <optional>

#include <unistd.h>

#include <CLI/CLI.hpp>

#include "common/config/learner_memory.h"
#include "common/config/run_config.h"
#include "common/nn/threads.h"
#include "common/rl/policy_file.h"
#include "common/transport/lcm_transport.h"
#include "common/util/atomic_file.h"
#include "common/util/check.h"
#include "common/util/dir_lock.h"
#include "common/util/process.h"
#include "learner/journal_replay.h"
#include "learner/learner_process.h"
#include "learner/policy_export.h"

int main(int argc, char** argv) {
  CLI::App app{"cher-learner: ingests transitions over LCM, trains, broadcasts weights"};
  std::string config_path, run_dir, replay_journal, replay_out;
  bool resume = false;
  int64_t until_step = -1;
  app.add_option("--config", config_path, "the run's resolved config.toml");
  app.add_option("--run-dir", run_dir, "the run directory to write");
  app.add_flag("--resume", resume, "continue from RUN_DIR/checkpoints/latest.ckpt");
  bool lock_held_by_parent = false;
  app.add_flag("--run-lock-held-by-parent", lock_held_by_parent,
               "the coordinator that started this learner holds RUN_DIR/run.lock for it "
               "(checked); otherwise the learner takes the lock itself");
  app.add_option("--replay", replay_journal,
                 "rebuild the learner from a run's journal.lcm alone (no LCM, no actors)");
  app.add_option("--out", replay_out, "with --replay: the folder to write the checkpoint into");
  app.add_option("--until-step", until_step, "with --replay: stop once this many steps are in");
  std::string write_policy;
  app.add_option("--write-policy", write_policy,
                 "keep the policy of a finished RUN_DIR that has none (policy.ckpt) from its "
                 "final checkpoint, and exit");
  int threads = 0;
  app.add_option("--threads", threads,
                 "with --replay: the threads its products use (default: the run's "
                 "learner.threads, at most the CPUs available); the weights are the same for any")
      ->check(CLI::Range(1, 1024));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return e.get_exit_code() == 0 ? app.exit(e) : (app.exit(e), cher::kExitUsage);
  }
  if (!write_policy.empty()) {
    if (!replay_journal.empty() || !config_path.empty() || !run_dir.empty() || resume) {
      std::fprintf(stderr, "cher-learner: --write-policy takes the run directory alone\n");
      return cher::kExitUsage;
    }
    try {
      const int64_t steps = cher::learner::WritePolicyFromCheckpoint(write_policy);
      std::printf("kept the policy of step %lld in %s/%s\n", static_cast<long long>(steps),
                  write_policy.c_str(), cher::rl::kPolicyFileName);
      return 0;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "cher-learner: %s\n", e.what());
      return cher::kExitFailure;
    }
  }
  if (!replay_journal.empty()) {
    if (replay_out.empty() || !config_path.empty() || !run_dir.empty() || resume) {
      std::fprintf(stderr, "cher-learner: --replay takes --out DIR [--until-step N] only\n");
      return cher::kExitUsage;
    }
    try {
      const auto result = cher::learner::ReplayJournal(
          replay_journal, replay_out,
          until_step >= 0 ? std::optional<int64_t>(until_step) : std::nullopt, threads);
      std::printf(
          "replayed %lld chunks (%lld ingest records checked, %lld resumes) of run %s: %lld "
          "steps, %lld worker updates at %d thread%s, %s products\n%s",
          static_cast<long long>(result.chunks), static_cast<long long>(result.records),
          static_cast<long long>(result.resumes), result.run_id.c_str(),
          static_cast<long long>(result.steps), static_cast<long long>(result.updates_worker),
          result.threads, result.threads == 1 ? "" : "s", result.precision.c_str(),
          cher::rl::ToText(result.params).c_str());
      return 0;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "cher-learner: %s\n", e.what());
      return cher::kExitFailure;
    }
  }
  if (config_path.empty() || run_dir.empty() || until_step >= 0 || !replay_out.empty() ||
      threads != 0) {
    std::fprintf(stderr,
                 "cher-learner: training needs --config and --run-dir (--out, --until-step and "
                 "--threads go with --replay; a run's threads are its learner.threads)\n");
    return cher::kExitUsage;
  }
  cher::DieWithParent();
  cher::OnStopSignal(&cher::learner::LearnerProcess::RequestStop);
  cher::config::RunConfig config;
  try {
    config = cher::config::LoadRunConfig(config_path);
    cher::config::TaskOf(config);  // the config must be resolved
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cher-learner: %s\n", e.what());
    return cher::kExitUsage;
  }
  // a start that fails fails again on a restart (exit 3: not retried); a failure while running
  // may not (exit 1)
  std::optional<cher::DirectoryLock> lock;
  std::optional<cher::transport::LcmTransport> transport;
  std::optional<cher::learner::LearnerProcess> learner;
  try {
    const std::string lock_path = run_dir + "/run.lock";
    if (lock_held_by_parent) {
      const auto holder = cher::DirectoryLock::ReadHolder(lock_path);
      CHER_THROW_UNLESS(
          holder && holder->pid == ::getppid() && cher::DirectoryLock::IsHeld(lock_path),
          "--run-lock-held-by-parent, but ", lock_path, " is ",
          holder ? "held by " + cher::DescribeHolder(*holder) : "not held",
          ", not by this learner's parent (pid ", ::getppid(), ")");
    } else {
      lock = cher::DirectoryLock::Acquire(lock_path, "cher-learner");
    }
    cher::config::CheckLearnerThreads(config);
    cher::config::CheckLearnerMemory(config, cher::config::MachineMemoryBytes(), config_path);
    cher::nn::SetThreads(config.learner.threads > 0 ? config.learner.threads
                                                    : cher::config::AutoLearnerThreads());
    transport.emplace(config.run.lcm_url);
    // refused for as long as the actors wait for a silent learner, it is dead to them anyway
    transport->SetRefusalLimit(config.actor.learner_timeout_s);
    learner.emplace(config, run_dir, resume, &*transport);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cher-learner: %s\n", e.what());
    return cher::kExitWillRecur;
  }
  try {
    return learner->Run();
  } catch (const cher::IoError& e) {
    std::fprintf(stderr, "cher-learner: %s\n", e.what());
    // a full disk stays full until someone frees it: restarting would fail the same way
    return e.out_of_space() ? cher::kExitWillRecur : cher::kExitFailure;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cher-learner: %s\n", e.what());
    return cher::kExitFailure;
  }
}
