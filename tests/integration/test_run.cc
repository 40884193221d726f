// The integration-test launcher (tests/integration/test_run.h).
#include "tests/integration/test_run.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "common/envs/registry.h"
#include "common/util/check.h"

namespace cher::testing {

namespace fs = std::filesystem;

// iproute2's ip, where Debian installs it
constexpr const char* kIpProgram = "/usr/sbin/ip";

std::string SmallPointMazeConfig(int64_t steps, uint64_t seed, const std::string& extra) {
  return "[run]\nenv = \"point-maze\"\nalgo = \"cher\"\nseed = " + std::to_string(seed) +
         "\nsteps = " + std::to_string(steps) + R"(
actors = 2
[algo]
learning_starts = 500
batch_size = 64
buffer_transitions = 20000
[algo.worker]
hidden = [64, 64]
[algo.manager]
hidden = [64, 64]
[exploration]
random_steps = 500
[learner]
threads = 1
weights_every_updates = 100
checkpoint_every_steps = 1000
log_interval_s = 0.5
[eval]
every_steps = 1000
episodes = 2
[actor]
learner_timeout_s = 20
)" + extra;
}

CsvRows ReadCsv(const std::string& path) {
  CsvRows rows;
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return rows;
  auto split = [](const std::string& text) {
    std::vector<std::string> cells;
    std::stringstream stream(text);
    std::string cell;
    while (std::getline(stream, cell, ',')) cells.push_back(cell);
    if (!text.empty() && text.back() == ',') cells.push_back("");
    return cells;
  };
  const std::vector<std::string> header = split(line);
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = split(line);
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < header.size() && i < cells.size(); ++i) row[header[i]] = cells[i];
    rows.push_back(row);
  }
  return rows;
}

void PollPause() { std::this_thread::sleep_for(std::chrono::milliseconds(50)); }

TestRun::TestRun(const std::string& toml) {
  config_ = config::ParseRunConfig(toml, "test config");
  const auto env = envs::MakeEnvironment(config_.run.env, config_.env);
  config::Resolve(env->spec(), &config_);
  std::random_device device;
  config_.run.run_id = config::MakeRunId(config_, device());
  root_ = fs::temp_directory_path() / ("cher-test-" + config_.run.run_id);
  run_dir_ = root_ + "/" + config_.run.run_id;
  fs::create_directories(run_dir_ + "/logs");
  std::ofstream(config_path()) << config::ToToml(config_);
}

TestRun::~TestRun() {
  for (const auto& [name, pid] : pids_) {
    if (!exit_codes_.count(name)) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }
  // kept when a test failed, or when CHER_KEEP_TEST_RUNS is set, for inspection
  if (!::testing::Test::HasFailure() && !std::getenv("CHER_KEEP_TEST_RUNS")) fs::remove_all(root_);
}

void TestRun::Start(const std::string& name, const std::vector<std::string>& extra,
                    const std::string& config, const std::string& netns) {
  const std::string config_file = config.empty() ? config_path() : config;
  std::vector<std::string> args;
  if (name == "learner") {
    args = {std::string(CHER_BIN_DIR) + "/cher-learner", "--config", config_file, "--run-dir",
            run_dir_};
  } else if (name == "eval") {
    args = {std::string(CHER_BIN_DIR) + "/cher-actor", "--config", config_file, "--eval"};
  } else {
    CHER_THROW_UNLESS(name.rfind("actor", 0) == 0, "unknown process name ", name);
    args = {std::string(CHER_BIN_DIR) + "/cher-actor", "--config", config_file, "--actor-id",
            name.substr(5)};
  }
  args.insert(args.end(), extra.begin(), extra.end());
  if (!netns.empty()) args.insert(args.begin(), {kIpProgram, "netns", "exec", netns});
  StartProgram(name, args, "");
}

void TestRun::StartProgram(const std::string& name, const std::vector<std::string>& program_args,
                           const std::string& stdout_path) {
  std::vector<std::string> args = program_args;
  const std::string log = run_dir_ + "/logs/" + name + ".log";
  const pid_t pid = ::fork();
  CHER_THROW_UNLESS(pid >= 0, "fork failed");
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    ::dup2(fd, 2);
    if (!stdout_path.empty()) {
      const int out = ::open(stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(out, 1);
    }
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  pids_[name] = pid;
  exit_codes_.erase(name);
}

std::string RunCommand(const std::string& command, int* exit_code) {
  std::FILE* pipe = ::popen(command.c_str(), "r");
  CHER_THROW_UNLESS(pipe != nullptr, "cannot run ", command);
  std::string out;
  char buffer[4096];
  for (size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) out.append(buffer, n);
  const int status = ::pclose(pipe);
  *exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return out;
}

void TestRun::Signal(const std::string& name, int signal) { ::kill(pids_.at(name), signal); }

int TestRun::Wait(const std::string& name, double timeout_s) {
  if (exit_codes_.count(name)) return exit_codes_[name];
  const pid_t pid = pids_.at(name);
  for (double waited = 0; waited <= timeout_s; waited += 0.05) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      exit_codes_[name] = code;
      return code;
    }
    PollPause();
  }
  return -1;
}

bool TestRun::Running(const std::string& name) { return pids_.count(name) && Wait(name, 0) == -1; }

std::string TestRun::Log(const std::string& name) const {
  std::ifstream in(run_dir_ + "/logs/" + name + ".log");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace cher::testing
