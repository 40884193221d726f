#pragma once
// Tests coordinator/ (shared helpers): temporary directories, a spec provider, the fake runtime.

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>

#include "common/envs/env.h"
#include "common/util/rng.h"
#include "support/point_task.h"
#include "tests/common/util/temp_dir.h"

namespace cher::coordinator::testing {

using cher::testing::TempDir;

/// The environments are built on other branches; the analytic point task stands in for the
/// facts of "point-maze" (and any name asked for), so resolution runs for real.
inline envs::EnvSpec PointSpec(const std::string& env, const envs::EnvOptions&) {
  envs::EnvSpec spec = support::PointTask().spec();
  spec.name = env;
  return spec;
}

inline std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

inline void WriteFile(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

/// A run directory of point-maze with a config (δ where `delta` is not 0, then `extra_config`'s
/// TOML) and curves that depend on the seed: progress.csv and eval.csv at steps 250·i + seed,
/// i = 1…4, its last evaluation its final one (success 0.8 + 0.1·seed, return 0).
inline void WriteRun(const std::filesystem::path& run, const std::string& algo, int seed,
                     double delta, const std::string& extra_config = "") {
  std::filesystem::create_directories(run);
  std::string config = "[run]\nenv = \"point-maze\"\nalgo = \"" + algo +
                       "\"\nsteps = 1000\nseed = " + std::to_string(seed) + "\nrun_id = \"" +
                       run.filename().string() + "\"\n[eval]\nevery_steps = 250\n";
  if (delta != 0) config += "[algo]\ndelta = " + std::to_string(delta) + "\n";
  WriteFile(run / "config.toml", config + extra_config);
  std::string progress = "steps,return_mean100,lambda,q_worker\n";
  std::string eval = "steps,weights_version,episodes,success_rate,average_return\n";
  for (int i = 1; i <= 4; ++i) {
    const int steps = 250 * i + seed;  // learner steps at evaluation differ a little by seed
    progress += std::to_string(steps) + "," + std::to_string(-10 + i + seed) + "," +
                std::to_string(0.01 * i) + "," + std::to_string(-5 + i) + "\n";
    eval += std::to_string(steps) + "," + std::to_string(i) + ",5," +
            std::to_string(0.2 * i + 0.1 * seed) + "," + std::to_string(-4 + i) + "\n";
  }
  WriteFile(run / "progress.csv", progress);
  WriteFile(run / "eval.csv", eval);
}

/// A final_eval.csv of common-v1 in `run`: two episodes of one target, each of success `success`
/// and return `ret`, by the policy of step 1000.
inline void WriteFinalEval(const std::filesystem::path& run, double success, double ret) {
  std::string csv = "episode,target,episode_seed,episode_set,policy_steps,success,return\n";
  for (int e = 0; e < 2; ++e) {
    csv += std::to_string(e) + ",0," + std::to_string(100 + e) + ",common-v1,1000," +
           std::to_string(success) + "," + std::to_string(ret) + "\n";
  }
  WriteFile(run / "final_eval.csv", csv);
}

inline int CountLines(const std::filesystem::path& path) {
  std::ifstream in(path);
  int n = 0;
  std::string line;
  while (std::getline(in, line)) n += !line.empty();
  return n;
}

/// Polls `done` every 10 ms for up to `timeout_s`.
inline bool WaitUntil(const std::function<bool()>& done, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return done();
}

/// Whether `pid` is gone (no process, or a zombie nobody reaped yet).
inline bool ProcessGone(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  if (!stat.good()) return true;
  std::string text((std::istreambuf_iterator<char>(stat)), {});
  const size_t paren = text.rfind(')');
  return paren != std::string::npos && paren + 2 < text.size() && text[paren + 2] == 'Z';
}

/// A directory with cher-learner and cher-actor linked to the fake runtime.
inline void MakeFakeBin(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  std::filesystem::create_symlink(CHER_FAKE_RUNTIME, dir / "cher-learner");
  std::filesystem::create_symlink(CHER_FAKE_RUNTIME, dir / "cher-actor");
}

/// A port range of its own per test process, so parallel test processes do not meet.
inline int TestBasePort() {
  Rng rng(static_cast<uint64_t>(::getpid()) * 7919u);
  return 20000 + static_cast<int>(rng.Below(20000));
}

}  // namespace cher::coordinator::testing
