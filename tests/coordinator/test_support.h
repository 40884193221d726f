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
