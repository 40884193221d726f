// Tests coordinator/ (helper): a stand-in for cher-learner and cher-actor with their command-line
// contract, so supervision, restarts, summaries and sweeps are tested with real processes while
// the runtime is built on another branch. Behaviour is chosen by the name it is called by.
//
// cher-learner --config C --run-dir D [--resume] [--run-lock-held-by-parent]: refuses to start
//   (exit 3) unless D/run.lock is held, as the real learner does when its coordinator says it
//   holds it; then writes progress.csv, eval.csv, transport.csv
//   and checkpoints/latest.ckpt in CHER_FAKE_ROWS rows (default 10) of CHER_FAKE_ROW_MS ms
//   (default 30) until run.steps, continuing from the checkpoint with --resume; then creates D/stop
//   (the "stop" the actors obey), waits CHER_FAKE_LINGER_MS (default 0) and exits 0. Every start
//   appends "fresh" or "resume" to D/starts.learner.
//   A run that reaches run.steps keeps a policy file (D/policy.ckpt) as the real one does.
// cher-actor --config C --actor-id N [--eval]: appends a line to D/starts.<name>, then waits for
//   D/stop and exits 0 (exits 1 after 60 s without it).
// cher-actor --final-eval P --episodes N --final-out F: writes F as the real one does, N rows per
//   target of the policy file P's task, returns 1 - 0.1·episode and success on even episodes.
// Both take SIGINT and SIGTERM as the real ones do (util::OnStopSignal, exit 0 at the next row or
// poll), after a start of CHER_FAKE_START_MS ms (default 0) without handlers.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>

#include "common/config/run_config.h"
#include "common/config/run_identity.h"
#include "common/rl/policy_file.h"
#include "common/util/atomic_file.h"
#include "common/util/dir_lock.h"
#include "common/util/process.h"

namespace fs = std::filesystem;

namespace {

std::atomic<bool> g_stop{false};
void RequestStop() { g_stop = true; }

int EnvInt(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::atoi(v) : fallback;
}

void Append(const fs::path& path, const std::string& line) {
  std::ofstream out(path, std::ios::app);
  out << line << "\n";
}

int Learner(const std::string& config_path, const fs::path& run_dir, bool resume) {
  const cher::config::RunConfig config = cher::config::LoadRunConfig(config_path);
  Append(run_dir / "starts.learner", resume ? "resume" : "fresh");
  const int rows = EnvInt("CHER_FAKE_ROWS", 10);
  const int row_ms = EnvInt("CHER_FAKE_ROW_MS", 30);
  const int64_t target = config.run.steps;
  int64_t steps = 0;
  const fs::path ckpt = run_dir / "checkpoints" / "latest.ckpt";
  if (resume) {
    std::ifstream in(ckpt);
    if (!(in >> steps)) {
      std::cerr << "fake learner: --resume without a readable checkpoint\n";
      return 1;
    }
  }
  fs::create_directories(run_dir / "checkpoints");
  const fs::path progress = run_dir / "progress.csv";
  const fs::path eval = run_dir / "eval.csv";
  if (!fs::exists(progress)) {
    Append(progress,
           "steps,episodes,steps_per_s,updates_worker,updates_manager,return_mean100,"
           "eval_success,lambda,lambda_loss,q_worker,critic_loss_worker,critic_loss_manager,"
           "actor_loss_worker,actor_loss_manager,rss_mb");
  }
  if (!fs::exists(eval)) Append(eval, "steps,weights_version,episodes,success_rate,average_return");
  const int64_t increment = std::max<int64_t>(1, target / rows);
  while (steps < target) {
    std::this_thread::sleep_for(std::chrono::milliseconds(row_ms));
    if (g_stop) return 0;  // stopped: its last checkpoint stands
    const int64_t before = steps;
    steps = std::min(target, steps + increment);
    const double f = static_cast<double>(steps) / static_cast<double>(target);
    // the figures are a fixed function of the step count, so tests can predict them
    const double q_worker = -10.0 + 5.0 * f;
    Append(progress, std::to_string(steps) + "," + std::to_string(steps / 50) + ",1000," +
                         std::to_string(steps) + "," + std::to_string(steps / 10) + "," +
                         std::to_string(-20.0 + 10.0 * f) + "," + std::to_string(f) + "," +
                         std::to_string(0.01 * f) + ",0.0," + std::to_string(q_worker) +
                         ",1.0,1.0,-1.0,-1.0,50.0");
    if (steps / config.eval.every_steps != before / config.eval.every_steps) {
      Append(eval, std::to_string(steps) + "," + std::to_string(steps / 100) + "," +
                       std::to_string(config.eval.episodes) + "," + std::to_string(f) + "," +
                       std::to_string(-15.0 + 10.0 * f));
    }
    std::ofstream(ckpt.string() + ".tmp") << steps << "\n";
    fs::rename(ckpt.string() + ".tmp", ckpt);
  }
  std::ofstream(run_dir / "transport.csv")
      << "actor,incarnation,chunks,lost,duplicates,late,rejected_run_id,staleness_mean\n"
      << "0,11,100,2,1,0,0,1.5\n1,12,120,3,0,1,0,2.5\nunattributed,0,0,0,0,0,4,\n";
  cher::rl::PolicyFile policy;
  policy.run_id = config.run.run_id;
  policy.env = config.run.env;
  policy.algo = config.run.algo;
  policy.steps = steps;
  policy.identity_hash = cher::config::IdentityHash(config);
  policy.config_toml = cher::config::ToToml(config);
  policy.acting.net_names = {"worker_actor"};
  policy.acting.net_params = {{0.5f}};
  cher::WriteFileAtomically((run_dir / cher::rl::kPolicyFileName).string(),
                            cher::rl::EncodePolicyFile(policy));
  std::ofstream(run_dir / "stop") << "stop\n";
  // like the real learner, it may outlive its actors' exit for a while (final checkpoint)
  std::this_thread::sleep_for(std::chrono::milliseconds(EnvInt("CHER_FAKE_LINGER_MS", 0)));
  return 0;
}

int FinalEval(const std::string& policy_path, int episodes, const std::string& out) {
  const cher::rl::PolicyFile policy = cher::rl::ReadPolicyFile(policy_path);
  const cher::config::RunConfig config = cher::config::ParseRunConfig(policy.config_toml, "policy");
  std::string text =
      "episode_set,policy_steps,target,target_x,target_y,episode,episode_seed,"
      "return,length,success";
  for (const std::string& extra : config.task.eval_extras) text += "," + extra;
  text += "\n";
  const size_t targets = std::max<size_t>(1, config.task.eval_targets.size());
  for (size_t t = 0; t < targets; ++t) {
    for (int e = 0; e < episodes; ++e) {
      text += "common-v1," + std::to_string(policy.steps) + "," + std::to_string(t) + ",0,0," +
              std::to_string(e) + "," + std::to_string(1000 + e) + "," +
              std::to_string(1.0 - 0.1 * e) + ",50," + (e % 2 == 0 ? "1" : "0");
      for (size_t k = 0; k < config.task.eval_extras.size(); ++k) text += ",0";
      text += "\n";
    }
  }
  cher::WriteFileAtomically(out, text);
  return 0;
}

int Actor(const fs::path& run_dir, const std::string& name) {
  Append(run_dir / ("starts." + name), std::to_string(::getpid()));
  for (int i = 0; i < 3000; ++i) {
    if (g_stop || fs::exists(run_dir / "stop")) return 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string self = fs::path(argv[0]).filename().string();
  std::string config;
  std::string run_dir;
  std::string actor_id = "0";
  bool resume = false;
  bool lock_held_by_parent = false;
  bool eval = false;
  std::string final_eval, final_out;
  int episodes = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--config" && i + 1 < argc) {
      config = argv[++i];
    } else if (arg == "--run-dir" && i + 1 < argc) {
      run_dir = argv[++i];
    } else if (arg == "--actor-id" && i + 1 < argc) {
      actor_id = argv[++i];
    } else if (arg == "--resume") {
      resume = true;
    } else if (arg == "--run-lock-held-by-parent") {
      lock_held_by_parent = true;
    } else if (arg == "--eval") {
      eval = true;
    } else if (arg == "--final-eval" && i + 1 < argc) {
      final_eval = argv[++i];
    } else if (arg == "--final-out" && i + 1 < argc) {
      final_out = argv[++i];
    } else if (arg == "--episodes" && i + 1 < argc) {
      episodes = std::atoi(argv[++i]);
    } else if (arg == "--help") {
      std::cout << self << " (test stand-in)\n";
      return 0;
    } else {
      std::cerr << self << ": unknown argument " << arg << "\n";
      return 2;
    }
  }
  if (self == "cher-actor" && !final_eval.empty()) {
    try {
      return FinalEval(final_eval, episodes, final_out);
    } catch (const std::exception& e) {
      std::cerr << self << ": " << e.what() << "\n";
      return 1;
    }
  }
  if (config.empty()) return 2;
  std::this_thread::sleep_for(std::chrono::milliseconds(EnvInt("CHER_FAKE_START_MS", 0)));
  cher::OnStopSignal(&RequestStop);
  try {
    if (self == "cher-learner") {
      if (run_dir.empty()) return 2;
      if (lock_held_by_parent && !cher::DirectoryLock::IsHeld(run_dir + "/run.lock")) {
        std::cerr << self << ": " << run_dir << "/run.lock is not held\n";
        return 3;
      }
      return Learner(config, run_dir, resume);
    }
    if (self == "cher-actor") {
      return Actor(fs::path(config).parent_path(), eval ? "eval" : "actor-" + actor_id);
    }
  } catch (const std::exception& e) {
    std::cerr << self << ": " << e.what() << "\n";
    return 1;
  }
  std::cerr << "fake_runtime: called as '" << self << "', expected cher-learner or cher-actor\n";
  return 2;
}
