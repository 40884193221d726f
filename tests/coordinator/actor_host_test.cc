// Tests coordinator/actor_host.cc: `cher-coordinator actors` feeding a real cher-learner on
// point-maze over LCM, inside the private network namespace of tests/netns_run.sh (its traffic
// never leaves it): the run is fed and finishes, a killed actor comes back as a new incarnation,
// and each bad input is refused before anything starts.
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/util/check.h"
#include "common/util/process.h"
#include "coordinator/actor_host.h"
#include "tests/integration/test_run.h"

namespace cher::testing {
namespace {

namespace fs = std::filesystem;

const std::string kCoordinator = std::string(CHER_BIN_DIR) + "/cher-coordinator";

// a small point-maze run without an eval actor, whose actors give a silent learner up after
// `learner_timeout_s`
std::string Config(int64_t steps, int learner_timeout_s = 20) {
  std::string toml = SmallPointMazeConfig(steps);
  const std::string eval = "[eval]\n";
  toml.replace(toml.find(eval), eval.size(), "[eval]\nenabled = false\n");
  const std::string timeout = "learner_timeout_s = 20";
  toml.replace(toml.find(timeout), timeout.size(),
               "learner_timeout_s = " + std::to_string(learner_timeout_s));
  return toml;
}

// `actors` on the run's config, under `name` (its stderr in the run's logs/<name>.log)
void StartActors(TestRun& run, const std::string& name, const std::vector<std::string>& extra) {
  std::vector<std::string> args = {kCoordinator, "actors", "--config", run.config_path()};
  args.insert(args.end(), extra.begin(), extra.end());
  run.StartProgram(name, args);
}

// The rows of transport.csv for actor `id`, one per incarnation.
CsvRows RowsOf(const TestRun& run, int id) {
  CsvRows rows;
  for (const auto& row : ReadCsv(run.run_dir() + "/transport.csv")) {
    if (row.at("actor") == std::to_string(id)) rows.push_back(row);
  }
  return rows;
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

int64_t Chunks(const CsvRows& rows) {
  int64_t chunks = 0;
  for (const auto& row : rows) chunks += std::stoll(row.at("chunks"));
  return chunks;
}

// The pid of the actor `id` that runs with `config` (any process of this machine whose command
// line holds both), 0 while there is none.
pid_t ActorPid(const std::string& config, int id) {
  const std::string wanted = std::string("--actor-id\0", 11) + std::to_string(id) + '\0';
  for (const fs::directory_entry& entry : fs::directory_iterator("/proc")) {
    std::ifstream cmdline(entry.path() / "cmdline");
    std::stringstream text;
    text << cmdline.rdbuf();
    const std::string line = text.str();
    if (line.find(wanted) != std::string::npos && line.find(config) != std::string::npos) {
      return static_cast<pid_t>(std::stol(entry.path().filename().string()));
    }
  }
  return 0;
}

// runs `actors ARGS` to its end: its exit code, and its output in `output`
int RunActors(const std::string& args, std::string* output) {
  int code = -1;
  *output = RunCommand(kCoordinator + " actors " + args + " 2>&1", &code);
  return code;
}

TEST(ActorHostTest, IdsAreARangeOrAListAndAnythingElseIsRefused) {
  EXPECT_EQ(coordinator::ParseActorIds("2-5"), (std::vector<int>{2, 3, 4, 5}));
  EXPECT_EQ(coordinator::ParseActorIds("7"), (std::vector<int>{7}));
  EXPECT_EQ(coordinator::ParseActorIds("1,3,4"), (std::vector<int>{1, 3, 4}));
  for (const char* bad : {"", "5-2", "1,1", "a", "1,,2", "-3", "64", "0-64", "1;2", "3-"}) {
    EXPECT_THROW(coordinator::ParseActorIds(bad), Error) << bad;
  }
}

TEST(ActorHostTest, ActorsOfAnotherHostFeedTheRunComeBackFromAKillAndExitZeroWhenItEnds) {
  // a budget that outlasts the check of taken ids below (2.5 s) on a fast machine
  TestRun run(Config(30000));
  run.Start("learner");
  StartActors(run, "actors", {"--ids", "1-2", "--listen-s", "1.5", "--status-s", "1"});
  ASSERT_TRUE(
      run.WaitFor([&] { return Chunks(RowsOf(run, 1)) > 0 && Chunks(RowsOf(run, 2)) > 0; }, 60))
      << run.Log("actors");

  // while they run, their ids are taken: a second host asking for 2 and 3 is refused, and
  // makes no folder
  const fs::path other_logs = fs::path(run.run_dir()) / "other-logs";
  std::string refused;
  EXPECT_EQ(RunActors("--config " + run.config_path() + " --ids 2-3 --listen-s 2 --logs " +
                          other_logs.string(),
                      &refused),
            kExitUsage);
  EXPECT_NE(refused.find("actor ids already running in run " + run.config().run.run_id + ": 2 (on"),
            std::string::npos)
      << refused;
  EXPECT_EQ(refused.find("3 (on"), std::string::npos) << refused;
  EXPECT_FALSE(fs::exists(other_logs));

  // actor 1 killed; actor 2 held (SIGSTOP) until actor 1's next incarnation has fed the
  // learner, so the run cannot end before it does, however fast this machine is
  const CsvRows before = RowsOf(run, 1);
  ASSERT_EQ(before.size(), 1u) << run.Log("learner");
  const std::string first_incarnation = before[0].at("incarnation");
  const pid_t killed = ActorPid(run.config_path(), 1);
  const pid_t held = ActorPid(run.config_path(), 2);
  ASSERT_GT(killed, 0) << run.Log("actors");
  ASSERT_GT(held, 0) << run.Log("actors");
  ASSERT_EQ(::kill(held, SIGSTOP), 0);
  ASSERT_EQ(::kill(killed, SIGKILL), 0);
  const bool fed = run.WaitFor(
      [&] {
        for (const auto& row : RowsOf(run, 1)) {
          if (row.at("incarnation") != first_incarnation && std::stoll(row.at("chunks")) > 0) {
            return true;
          }
        }
        return false;
      },
      30);
  ::kill(held, SIGCONT);
  ASSERT_TRUE(fed) << run.Log("actors");

  // the run ends at its budget; the actors' command with it, saying why
  ASSERT_EQ(run.Wait("learner", 120), 0) << run.Log("learner");
  ASSERT_EQ(run.Wait("actors", 40), 0) << run.Log("actors");
  const std::string log = run.Log("actors");
  EXPECT_TRUE(std::regex_search(log, std::regex("actor-1: signal 9.*, restarted as pid"))) << log;
  EXPECT_NE(log.find("every actor ended: the learner stopped the run (step budget reached)"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("actors 2 of 2 running"), std::string::npos) << log;

  // the learner took chunks from both incarnations of actor 1 and from actor 2, none from 0
  const CsvRows one = RowsOf(run, 1);
  ASSERT_EQ(one.size(), 2u) << ReadText(run.run_dir() + "/transport.csv");
  for (const auto& row : one) EXPECT_GT(std::stoll(row.at("chunks")), 0);
  EXPECT_GT(Chunks(RowsOf(run, 2)), 0);
  EXPECT_TRUE(RowsOf(run, 0).empty());
  // each actor's stderr is in its log, in the folder beside the config named for this host
  const fs::path logs = fs::path(run.run_dir()) / ("actors-" + HostName());
  for (const char* name : {"actor-1.log", "actor-2.log"}) {
    EXPECT_NE(ReadText(logs / name).find("learner says stop"), std::string::npos) << name;
  }
}

TEST(ActorHostTest, ARunThatIsNotLiveIsRefusedTouchingNothing) {
  TestRun run(Config(12000));
  const fs::path logs = fs::path(run.run_dir()) / ("actors-" + HostName());
  std::string output;

  // no learner heard
  EXPECT_EQ(RunActors("--config " + run.config_path() + " --ids 1 --listen-s 1", &output),
            kExitUsage);
  EXPECT_NE(output.find("no learner of run " + run.config().run.run_id + " heard on"),
            std::string::npos)
      << output;
  EXPECT_NE(output.find("ttl=0, which reaches only the learner's own host"), std::string::npos)
      << output;
  EXPECT_FALSE(fs::exists(logs));

  // ttl=0, and the run directory's pids.json says the learner is on another host
  std::ofstream(run.run_dir() + "/pids.json") << R"({"host": "another-host", "processes": []})";
  EXPECT_EQ(RunActors("--config " + run.config_path() + " --ids 1 --listen-s 1", &output),
            kExitUsage);
  EXPECT_NE(output.find("has ttl=0, which keeps its traffic on the learner's host 'another-host' "
                        "(the run directory's pids.json names it); this host is '" +
                        HostName() + "'"),
            std::string::npos)
      << output;
  EXPECT_FALSE(fs::exists(logs));

  // a file that is no run config, and ids that are no ids
  const std::string garbage = run.run_dir() + "/garbage.toml";
  std::ofstream(garbage) << "[run\nsteps = ";
  EXPECT_EQ(RunActors("--config " + garbage + " --ids 1", &output), kExitUsage);
  EXPECT_NE(output.find("garbage.toml"), std::string::npos) << output;
  EXPECT_EQ(RunActors("--config " + run.config_path() + " --ids 5-2", &output), kExitUsage);
  EXPECT_NE(output.find("the range ends before it begins"), std::string::npos) << output;
  EXPECT_FALSE(fs::exists(logs));
}

TEST(ActorHostTest, ALearnerThatFallsSilentIsGivenUpAndTheCommandFails) {
  TestRun run(Config(100000000, 3));
  run.Start("learner");
  StartActors(run, "actors", {"--ids", "1", "--listen-s", "1.5"});
  ASSERT_TRUE(run.WaitFor([&] { return Chunks(RowsOf(run, 1)) >= 2; }, 60)) << run.Log("actors");
  run.Signal("learner", SIGKILL);
  EXPECT_EQ(run.Wait("actors", 30), kExitFailure) << run.Log("actors");
  EXPECT_NE(run.Log("actors").find("has been silent for"), std::string::npos) << run.Log("actors");
}

}  // namespace
}  // namespace cher::testing
