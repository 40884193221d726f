// Tests coordinator/train.cc with real processes: the fake runtime (fake_runtime.cc) keeps the
// learner's and actors' command-line and file contract while the runtime is built elsewhere.
#include "coordinator/train.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <climits>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "common/util/csv.h"
#include "coordinator/status.h"
#include "tests/coordinator/test_support.h"

namespace cher::coordinator {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::CountLines;
using testing::PointSpec;
using testing::ProcessGone;
using testing::ReadFile;
using testing::TempDir;
using testing::WaitUntil;

class TrainTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::MakeFakeBin(dir_.path() / "bin");
    ::setenv("CHER_CONFIGS_DIR", CHER_SOURCE_DIR "/configs", 1);
    ::setenv("CHER_FAKE_ROWS", "10", 1);
    ::setenv("CHER_FAKE_ROW_MS", "30", 1);
    request_.env = "point-maze";
    request_.algo = "cher";
    request_.steps = 1000;
    request_.actors = 2;
    request_.sets = {"eval.every_steps=200", "eval.episodes=3",
                     "run.lcm_url=\"udpm://239.255.76.67:" +
                         std::to_string(testing::TestBasePort()) + "?ttl=0\""};
    options_.out = (dir_.path() / "runs").string();
    options_.bin_dir = (dir_.path() / "bin").string();
    options_.port_lock_dir = (dir_.path() / "ports").string();
    options_.progress_s = 0.2;
    options_.stop_grace_s = 2;
  }

  TrainResult RunTrain() {
    std::ostringstream out;
    std::ostringstream err;
    const TrainResult result = Train(request_, options_, PointSpec, out, err);
    out_ = out.str();
    err_ = err.str();
    return result;
  }

  json Summary(const std::string& run_dir) {
    return json::parse(ReadFile(fs::path(run_dir) / "summary.json"));
  }

  // the pid of child `name` in pids.json, once it runs
  pid_t ChildPid(const fs::path& run_dir, const std::string& name) {
    pid_t pid = 0;
    WaitUntil(
        [&] {
          try {
            const json pids = json::parse(ReadFile(run_dir / "pids.json"));
            for (const json& p : pids["processes"]) {
              if (p["name"] == name && p["running"]) pid = p["pid"];
            }
          } catch (const json::exception&) {
          }
          return pid != 0;
        },
        10.0);
    return pid;
  }

  TempDir dir_;
  TrainRequest request_;
  TrainOptions options_;
  std::string out_;
  std::string err_;
};

TEST(FinishedLearnersStopReasonTest, TheBudgetIsStepsReachedAndAnEarlyStopSaysWhy) {
  TempDir dir;
  auto reason = [&](const std::string& log) {
    const fs::path path = dir.path() / "learner.log";
    std::ofstream(path) << log;
    return FinishedLearnersStopReason(path.string());
  };
  EXPECT_EQ(reason("[learner] resumed\n[learner] finishing: step budget reached and evaluated\n"),
            "steps reached");
  EXPECT_EQ(reason("[learner] finishing: step budget reached without the final evaluation: x\n"),
            "steps reached");
  EXPECT_EQ(reason("[learner] finishing: stop requested by signal\n[learner] resumed\n"
                   "[learner] finishing: evaluation success 0.9 reached eval.stop_success\n"),
            "evaluation success 0.9 reached eval.stop_success");
  EXPECT_EQ(reason("[learner] no such line\n"), "steps reached");
  EXPECT_EQ(FinishedLearnersStopReason((dir.path() / "none.log").string()), "steps reached");
}

TEST_F(TrainTest, FinishedRunWritesConfigSummaryAndReport) {
  const TrainResult result = RunTrain();
  ASSERT_EQ(result.exit_code, 0) << err_;
  const fs::path run = result.run_dir;
  // the run directory is printed first, named by the run id
  EXPECT_EQ(out_.substr(0, out_.find('\n')), run.string());
  EXPECT_EQ(run.parent_path(), fs::path(options_.out));
  EXPECT_EQ(run.filename().string().rfind("point-maze-cher-s0-", 0), 0u) << run;
  const config::RunConfig config = config::LoadRunConfig((run / "config.toml").string());
  EXPECT_EQ(config.run.run_id, run.filename().string());
  EXPECT_EQ(config.run.lcm_url,
            "udpm://239.255.76.67:" + std::to_string(testing::TestBasePort()) + "?ttl=0");
  EXPECT_EQ(config.eval.episodes, 3);

  const json summary = Summary(run.string());
  EXPECT_EQ(summary["steps"], 1000.0);
  EXPECT_EQ(summary["target_steps"], 1000);
  EXPECT_EQ(summary["stop_reason"], "steps reached");
  EXPECT_DOUBLE_EQ(summary["final_eval"]["success_rate"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(summary["final_eval"]["average_return"].get<double>(), -5.0);
  EXPECT_DOUBLE_EQ(summary["return_mean100"].get<double>(), -10.0);
  EXPECT_GT(summary["wall_s"].get<double>(), 0.2);
  // transport totals over the (actor, incarnation) rows of transport.csv
  EXPECT_EQ(summary["transport"]["chunks"], 220.0);
  EXPECT_EQ(summary["transport"]["lost"], 5.0);
  EXPECT_EQ(summary["transport"]["rejected_run_id"], 4.0);
  EXPECT_EQ(summary["transport"]["staleness_mean_max"], 2.5);
  for (const char* name : {"coordinator", "learner", "actor-0", "actor-1", "eval"}) {
    EXPECT_GT(summary["peak_rss_mb"][name].get<double>(), 0.1) << name;
  }
  EXPECT_EQ(CountLines(run / "starts.eval"), 1);
  EXPECT_TRUE(fs::exists(run / "logs" / "learner.log"));
  EXPECT_TRUE(fs::exists(run / "logs" / "actor-1.log"));
  EXPECT_TRUE(fs::exists(run / "report" / "README.md"));
  EXPECT_TRUE(fs::exists(run / "report" / "eval_success.png"));

  // status lists it as finished, with its steps
  std::ostringstream status;
  EXPECT_EQ(PrintStatus(options_.out, status), 1);
  EXPECT_NE(status.str().find(config.run.run_id), std::string::npos);
  EXPECT_NE(status.str().find("finished"), std::string::npos) << status.str();
  EXPECT_NE(status.str().find("1000/1000"), std::string::npos) << status.str();
}

TEST_F(TrainTest, ActorsStoppingBeforeTheLearnerExitsIsNoFailure) {
  ::setenv("CHER_FAKE_LINGER_MS", "600", 1);
  const TrainResult result = RunTrain();
  ::unsetenv("CHER_FAKE_LINGER_MS");
  ASSERT_EQ(result.exit_code, 0) << err_;
  EXPECT_EQ(Summary(result.run_dir)["stop_reason"], "steps reached");
}

TEST_F(TrainTest, RunDirectoryIsNeverOverwritten) {
  options_.run_id = "point-maze-cher-s0-abcdef";
  ASSERT_EQ(RunTrain().exit_code, 0) << err_;
  const fs::path run = fs::path(options_.out) / options_.run_id;
  const std::string summary = ReadFile(run / "summary.json");
  const std::string progress = ReadFile(run / "progress.csv");
  const TrainResult again = RunTrain();
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_NE(err_.find("never overwritten"), std::string::npos) << err_;
  EXPECT_EQ(ReadFile(run / "summary.json"), summary);
  EXPECT_EQ(ReadFile(run / "progress.csv"), progress);
  EXPECT_EQ(CountLines(run / "starts.learner"), 1);
}

TEST_F(TrainTest, BadConfigIsRejectedBeforeAnythingStarts) {
  request_.sets.push_back("algo.lamda=0.2");
  const TrainResult result = RunTrain();
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_NE(err_.find("algo.lamda"), std::string::npos) << err_;
  EXPECT_FALSE(fs::exists(options_.out) && !fs::is_empty(options_.out));
}

TEST_F(TrainTest, KilledActorIsRestartedAndTheRunFinishes) {
  ::setenv("CHER_FAKE_ROWS", "20", 1);
  ::setenv("CHER_FAKE_ROW_MS", "100", 1);
  options_.run_id = "point-maze-cher-s0-000001";
  const fs::path run = fs::path(options_.out) / options_.run_id;
  TrainResult result;
  std::thread coordinator([&] { result = RunTrain(); });
  const pid_t actor = ChildPid(run, "actor-1");
  ASSERT_GT(actor, 0);
  ASSERT_TRUE(WaitUntil([&] { return CountLines(run / "starts.actor-1") == 1; }, 5.0));
  ASSERT_EQ(::kill(actor, SIGKILL), 0);
  coordinator.join();
  ASSERT_EQ(result.exit_code, 0) << err_;
  EXPECT_EQ(CountLines(run / "starts.actor-1"), 2);  // a new incarnation
  EXPECT_EQ(CountLines(run / "starts.actor-0"), 1);
  const json summary = Summary(run.string());
  EXPECT_EQ(summary["restarts"]["actor-1"], 1);
  EXPECT_EQ(summary["restarts"]["actor-0"], 0);
  EXPECT_NE(err_.find("actor-1: signal 9"), std::string::npos) << err_;
}

TEST_F(TrainTest, KilledLearnerResumesFromItsCheckpoint) {
  ::setenv("CHER_FAKE_ROWS", "20", 1);
  ::setenv("CHER_FAKE_ROW_MS", "100", 1);
  options_.run_id = "point-maze-cher-s0-000002";
  const fs::path run = fs::path(options_.out) / options_.run_id;
  TrainResult result;
  std::thread coordinator([&] { result = RunTrain(); });
  const pid_t learner = ChildPid(run, "learner");
  ASSERT_GT(learner, 0);
  ASSERT_TRUE(WaitUntil([&] { return CountLines(run / "progress.csv") >= 4; }, 10.0));
  ASSERT_EQ(::kill(learner, SIGKILL), 0);
  coordinator.join();
  ASSERT_EQ(result.exit_code, 0) << err_;
  EXPECT_EQ(ReadFile(run / "starts.learner"), "fresh\nresume\n");
  EXPECT_EQ(*CsvTable::Read((run / "progress.csv").string()).Last("steps"), 1000.0);
  EXPECT_EQ(Summary(run.string())["restarts"]["learner"], 1);
}

TEST_F(TrainTest, DeadCoordinatorLeavesNoProcessAndTheRunResumes) {
  ::setenv("CHER_FAKE_ROWS", "40", 1);
  ::setenv("CHER_FAKE_ROW_MS", "100", 1);
  options_.run_id = "point-maze-cher-s0-000003";
  const fs::path run = fs::path(options_.out) / options_.run_id;
  const pid_t coordinator = ::fork();
  ASSERT_GE(coordinator, 0);
  if (coordinator == 0) {
    std::ostringstream out;
    std::ostringstream err;
    ::_exit(Train(request_, options_, PointSpec, out, err).exit_code);
  }
  std::vector<pid_t> children;
  for (const char* name : {"learner", "actor-0", "actor-1", "eval"}) {
    children.push_back(ChildPid(run, name));
    ASSERT_GT(children.back(), 0) << name;
  }
  ASSERT_TRUE(WaitUntil([&] { return CountLines(run / "progress.csv") >= 3; }, 10.0));
  ASSERT_EQ(::kill(coordinator, SIGKILL), 0);
  ::waitpid(coordinator, nullptr, 0);
  for (pid_t pid : children) {
    EXPECT_TRUE(WaitUntil([pid] { return ProcessGone(pid); }, 5.0)) << pid << " outlived it";
  }
  EXPECT_FALSE(fs::exists(run / "summary.json"));
  std::ostringstream status;
  PrintStatus(run.string(), status);
  EXPECT_NE(status.str().find("stopped"), std::string::npos) << status.str();

  // the unfinished run continues from its checkpoint
  ::setenv("CHER_FAKE_ROW_MS", "10", 1);
  TrainOptions resume = options_;
  resume.run_id.clear();
  resume.resume_dir = run.string();
  std::ostringstream out;
  std::ostringstream err;
  const TrainResult result = Train({}, resume, PointSpec, out, err);
  ASSERT_EQ(result.exit_code, 0) << err.str();
  EXPECT_EQ(ReadFile(run / "starts.learner"), "fresh\nresume\n");
  EXPECT_TRUE(fs::exists(run / "summary.json"));
  EXPECT_EQ(*CsvTable::Read((run / "progress.csv").string()).Last("steps"), 1000.0);
}

TEST_F(TrainTest, ASecondCoordinatorOnARunningRunIsRefusedAtOnceAndTheFirstFinishes) {
  ::setenv("CHER_FAKE_ROWS", "20", 1);
  ::setenv("CHER_FAKE_ROW_MS", "100", 1);
  options_.run_id = "point-maze-cher-s0-000006";
  const fs::path run = fs::path(options_.out) / options_.run_id;
  const pid_t first = ::fork();
  ASSERT_GE(first, 0);
  if (first == 0) {
    std::ostringstream out;
    std::ostringstream err;
    ::_exit(Train(request_, options_, PointSpec, out, err).exit_code);
  }
  ASSERT_GT(ChildPid(run, "learner"), 0);
  const std::string config_before = ReadFile(run / "config.toml");
  TrainOptions second = options_;
  second.run_id.clear();
  second.resume_dir = run.string();
  std::ostringstream out;
  std::ostringstream err;
  const auto started = std::chrono::steady_clock::now();
  const TrainResult refused = Train({}, second, PointSpec, out, err);
  EXPECT_LT(std::chrono::steady_clock::now() - started, std::chrono::seconds(2));
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_NE(err.str().find("run.lock is held by pid " + std::to_string(first)), std::string::npos)
      << err.str();
  EXPECT_NE(err.str().find("cher-coordinator train"), std::string::npos) << err.str();
  EXPECT_EQ(ReadFile(run / "config.toml"), config_before);  // its port was not rewritten
  int status = 0;
  ASSERT_EQ(::waitpid(first, &status, 0), first);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_TRUE(fs::exists(run / "summary.json"));
  EXPECT_EQ(ReadFile(run / "starts.learner"), "fresh\n");
}

TEST_F(TrainTest, InterruptStopsTheRunUnfinishedAndResumable) {
  ::setenv("CHER_FAKE_ROWS", "40", 1);
  ::setenv("CHER_FAKE_ROW_MS", "100", 1);
  options_.run_id = "point-maze-cher-s0-000004";
  const fs::path run = fs::path(options_.out) / options_.run_id;
  TrainResult result;
  std::thread coordinator([&] { result = RunTrain(); });
  // pids.json is first written inside the supervision loop, once Ctrl-C is handled
  const pid_t learner = ChildPid(run, "learner");
  ASSERT_GT(learner, 0);
  ASSERT_EQ(::kill(::getpid(), SIGINT), 0);
  coordinator.join();
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_NE(err_.find("interrupted"), std::string::npos) << err_;
  EXPECT_NE(err_.find("--resume " + run.string()), std::string::npos) << err_;
  EXPECT_FALSE(fs::exists(run / "summary.json"));
  EXPECT_TRUE(ProcessGone(learner));
  EXPECT_EQ(json::parse(ReadFile(run / "pids.json")).value("stop_reason", ""), "interrupted");
}

TEST_F(TrainTest, AResumeRefusesAnEditedConfigAndTouchesNothing) {
  // a run left unfinished (its summary.json gone, as if it had been stopped)
  options_.run_id = "point-maze-cher-s0-000005";
  ASSERT_EQ(RunTrain().exit_code, 0) << err_;
  const fs::path run = fs::path(options_.out) / options_.run_id;
  ASSERT_TRUE(fs::exists(run / "identity.json"));
  fs::remove(run / "summary.json");
  const std::string pristine = ReadFile(run / "config.toml");
  const std::string pids = ReadFile(run / "pids.json");
  const std::string log = ReadFile(run / "logs" / "coordinator.log");
  TrainOptions resume = options_;
  resume.run_id.clear();
  resume.resume_dir = run.string();
  // each edit a user could make to a stopped run's config.toml (a key's new value), and what
  // the refusal names
  struct Edit {
    std::string key, value, named;
  };
  const std::vector<Edit> edits = {
      {"lambda", "0.125", "algo.lambda: "},
      {"steps", "5000", "run.steps: 1000 → 5000"},
      {"env", "\"ant-maze\"", "run.env: \"point-maze\" → \"ant-maze\""},
      {"run_id", "\"point-maze-cher-s0-000009\"", "sealed as run point-maze-cher-s0-000005"}};
  for (const auto& [key, value, named] : edits) {
    std::string text = pristine;
    const size_t at = text.find("\n" + key + " = ");
    ASSERT_NE(at, std::string::npos) << key;
    const size_t from = at + key.size() + 4;
    text.replace(from, text.find('\n', from) - from, value);
    std::ofstream(run / "config.toml") << text;
    std::ostringstream out, err;
    const TrainResult result = Train({}, resume, PointSpec, out, err);
    EXPECT_EQ(result.exit_code, 2) << key << "\n" << err.str();
    EXPECT_NE(err.str().find(named), std::string::npos) << err.str();
    // nothing started, nothing written
    EXPECT_EQ(ReadFile(run / "pids.json"), pids);
    EXPECT_EQ(ReadFile(run / "logs" / "coordinator.log"), log);
    EXPECT_EQ(ReadFile(run / "starts.learner"), "fresh\n");
  }
  // the learner's thread count and the LCM port may change between segments: it resumes
  std::string text = pristine;
  std::ofstream(run / "config.toml") << text.replace(text.find("threads = "), 11, "threads = 1");
  std::ostringstream out, err;
  EXPECT_EQ(Train({}, resume, PointSpec, out, err).exit_code, 0) << err.str();
  EXPECT_EQ(ReadFile(run / "starts.learner"), "fresh\nresume\n");
}

TEST_F(TrainTest, AStalledLearnerIsNamedAndTheRunStopsBeforeItsActorsAreBlamed) {
  // the learner's process stops (SIGSTOP) mid-run: it runs, but writes nothing
  ::setenv("CHER_FAKE_ROWS", "100", 1);
  ::setenv("CHER_FAKE_ROW_MS", "50", 1);
  request_.sets.push_back("actor.learner_timeout_s=1.5");
  request_.sets.push_back("learner.log_interval_s=0.2");
  options_.run_id = "point-maze-cher-s0-000006";
  const fs::path run = fs::path(options_.out) / options_.run_id;
  TrainResult result;
  std::thread coordinator([&] { result = RunTrain(); });
  const pid_t learner = ChildPid(run, "learner");
  ASSERT_GT(learner, 0);
  ASSERT_TRUE(WaitUntil([&] { return CountLines(run / "progress.csv") >= 3; }, 10.0));
  ASSERT_EQ(::kill(learner, SIGSTOP), 0);
  // meanwhile status says the learner is silent, with no ETA to promise
  EXPECT_TRUE(WaitUntil(
      [&] {
        std::ostringstream status;
        PrintStatus(run.string(), status);
        return status.str().find("silent") != std::string::npos &&
               status.str().find("the learner has written no progress for") != std::string::npos;
      },
      10.0));
  coordinator.join();
  ::kill(learner, SIGCONT);  // in case it outlived the run
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_NE(err_.find("the learner (pid " + std::to_string(learner) + ") stalled"),
            std::string::npos)
      << err_;
  EXPECT_EQ(err_.find("every training actor has failed"), std::string::npos) << err_;
  const json pids = json::parse(ReadFile(run / "pids.json"));
  EXPECT_NE(pids.value("stop_reason", "").find("stalled"), std::string::npos) << pids.dump();
  EXPECT_TRUE(WaitUntil([&] { return ProcessGone(learner); }, 10.0));
}

TEST_F(TrainTest, ARunDirectoryTooLongForItsFilesIsRefusedBeforeItIsMade) {
  // --out so deep that the run directory and its run.lock fit the path limit but its
  // config.toml does not (once, that left a run directory holding only its lock): refused up
  // front, before anything is made
  options_.run_id = "point-maze-cher-s0-000007";
  fs::path out = fs::absolute(options_.out);
  const size_t run_dir_size = PATH_MAX - 1 - 10;  // "/run.lock" fits, "/config.toml" does not
  const size_t room = run_dir_size - options_.run_id.size() - 1;
  while (out.string().size() + 200 < room) out /= std::string(199, 'd');
  out /= std::string(room - out.string().size() - 1, 'e');
  ASSERT_EQ((out / options_.run_id).string().size(), run_dir_size);
  options_.out = out.string();
  const TrainResult result = RunTrain();
  EXPECT_EQ(result.exit_code, 2) << err_;
  EXPECT_NE(err_.find("would pass the system's path limit"), std::string::npos) << err_;
  EXPECT_FALSE(fs::exists(out / options_.run_id));
}

TEST_F(TrainTest, StopsEarlyAtTheEvalTarget) {
  ::setenv("CHER_FAKE_ROWS", "50", 1);
  ::setenv("CHER_FAKE_ROW_MS", "40", 1);
  options_.stop_at_eval_success = 0.39;
  const TrainResult result = RunTrain();
  ASSERT_EQ(result.exit_code, 0) << err_;
  const json summary = Summary(result.run_dir);
  EXPECT_NE(summary["stop_reason"].get<std::string>().find("eval success 0.400"), std::string::npos)
      << summary["stop_reason"];
  EXPECT_LT(summary["steps"].get<double>(), 1000.0);
}

}  // namespace
}  // namespace cher::coordinator
