// Tests common/util/supervisor.cc with real child processes.
#include "common/util/supervisor.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <iostream>

#include "common/util/check.h"
#include "tests/coordinator/test_support.h"

namespace cher::coordinator {
namespace {

using testing::MakeFakeBin;
using testing::ProcessGone;
using testing::ReadFile;
using testing::TempDir;
using testing::WaitUntil;

ChildSpec Sleeper(const std::string& name, int max_restarts) {
  ChildSpec spec;
  spec.name = name;
  spec.argv = {"/bin/sleep", "30"};
  spec.max_restarts = max_restarts;
  return spec;
}

TEST(SupervisorTest, RunLogsTheOutputAndReturnsTheExitCode) {
  TempDir dir;
  ChildSpec spec;
  spec.name = "sh";
  spec.argv = {"/bin/sh", "-c", "echo out; echo err >&2; exit 3"};
  spec.log_path = dir.str() + "/sh.log";
  EXPECT_EQ(Supervisor().Run(spec), 3);
  EXPECT_EQ(ReadFile(spec.log_path), "out\nerr\n");
  spec.argv = {"/no/such/program"};
  EXPECT_EQ(Supervisor().Run(spec), 127);
  EXPECT_NE(ReadFile(spec.log_path).find("cannot execute /no/such/program"), std::string::npos);
}

TEST(SupervisorTest, ABodyRunsInAForkedChildWithItsOutputInTheLog) {
  // how a sweep runs its points: `train` in a child of the sweep's own binary
  TempDir dir;
  ChildSpec spec;
  spec.name = "body";
  spec.log_path = dir.str() + "/body.log";
  const pid_t parent = ::getpid();
  spec.body = [parent] {
    std::cout << "in the child: " << (::getpid() != parent) << "\n";
    std::cerr << "to the log too\n";
    return 5;
  };
  EXPECT_EQ(Supervisor().Run(spec), 5);
  EXPECT_EQ(ReadFile(spec.log_path), "in the child: 1\nto the log too\n");
  // what escapes the body is its failure, told in the log
  spec.body = []() -> int { throw Error("a bad point"); };
  EXPECT_EQ(Supervisor().Run(spec), 1);
  EXPECT_NE(ReadFile(spec.log_path).find("error: a bad point"), std::string::npos);
  ChildSpec nothing;
  nothing.name = "nothing";
  EXPECT_THROW(Supervisor().Start(nothing), Error);
}

TEST(SupervisorTest, KilledChildIsRestartedAsANewProcess) {
  Supervisor dut;
  dut.Start(Sleeper("actor-0", 2));
  const pid_t first = dut.status("actor-0").pid;
  ASSERT_EQ(::kill(first, SIGKILL), 0);
  std::vector<ChildEvent> events;
  ASSERT_TRUE(WaitUntil(
      [&] {
        for (const ChildEvent& e : dut.Poll()) events.push_back(e);
        return !events.empty();
      },
      5.0));
  EXPECT_TRUE(events[0].restarted) << events[0].what;
  EXPECT_NE(events[0].what.find("signal 9"), std::string::npos) << events[0].what;
  const ChildStatus& s = dut.status("actor-0");
  EXPECT_EQ(s.state, ChildState::kRunning);
  EXPECT_NE(s.pid, first);
  EXPECT_EQ(s.starts, 2);
  EXPECT_EQ(s.restarts, 1);
  EXPECT_TRUE(ProcessGone(first));
}

TEST(SupervisorTest, RestartsStopAtTheLimitAndFinalCodesAreNotRestarted) {
  Supervisor dut;
  ChildSpec failing;
  failing.name = "failing";
  failing.argv = {"/bin/sh", "-c", "exit 1"};
  failing.max_restarts = 2;
  dut.Start(failing);
  ChildSpec bad_args;
  bad_args.name = "bad-args";
  bad_args.argv = {"/bin/sh", "-c", "exit 2"};
  bad_args.max_restarts = 5;
  dut.Start(bad_args);
  ChildSpec ok;
  ok.name = "ok";
  ok.argv = {"/bin/true"};
  ok.max_restarts = 5;
  dut.Start(ok);
  ASSERT_TRUE(dut.WaitFor([](const std::string&) { return true; }, 10.0));
  EXPECT_EQ(dut.status("failing").state, ChildState::kFailed);
  EXPECT_EQ(dut.status("failing").starts, 3);  // the first start and 2 restarts
  EXPECT_EQ(dut.status("bad-args").state, ChildState::kFailed);
  EXPECT_EQ(dut.status("bad-args").starts, 1);
  EXPECT_EQ(dut.status("ok").state, ChildState::kFinished);
  EXPECT_EQ(dut.status("ok").starts, 1);
}

TEST(SupervisorTest, RestartUsesTheRestartArguments) {
  TempDir dir;
  const std::string marker = (dir.path() / "argv").string();
  Supervisor dut;
  ChildSpec spec;
  spec.name = "learner";
  spec.argv = {"/bin/sh", "-c", "echo first >> " + marker + "; exit 1"};
  spec.restart_argv = [marker] {
    return std::vector<std::string>{"/bin/sh", "-c", "echo resume >> " + marker};
  };
  spec.max_restarts = 3;
  dut.Start(spec);
  ASSERT_TRUE(dut.WaitFor([](const std::string&) { return true; }, 10.0));
  EXPECT_EQ(ReadFile(marker), "first\nresume\n");
  EXPECT_EQ(dut.status("learner").state, ChildState::kFinished);
}

TEST(SupervisorTest, OutputGoesToTheLogAndPeakRssIsMeasured) {
  TempDir dir;
  const std::string log = (dir.path() / "child.log").string();
  Supervisor dut;
  ChildSpec spec;
  spec.name = "talker";
  spec.argv = {"/bin/sh", "-c", "echo out; echo err >&2"};
  spec.log_path = log;
  dut.Start(spec);
  ASSERT_TRUE(dut.WaitFor([](const std::string&) { return true; }, 10.0));
  EXPECT_EQ(ReadFile(log), "out\nerr\n");
  EXPECT_GT(dut.status("talker").peak_rss_kb, 0);
}

TEST(SupervisorTest, StopEndsChildrenWithoutRestart) {
  Supervisor dut;
  dut.Start(Sleeper("a", 5));
  dut.Start(Sleeper("b", 5));
  const pid_t a = dut.status("a").pid;
  const pid_t b = dut.status("b").pid;
  dut.StopAll(5.0);
  EXPECT_EQ(dut.status("a").state, ChildState::kStopped);
  EXPECT_EQ(dut.status("b").state, ChildState::kStopped);
  EXPECT_EQ(dut.status("a").starts, 1);
  EXPECT_TRUE(ProcessGone(a));
  EXPECT_TRUE(ProcessGone(b));
  EXPECT_FALSE(dut.AnyRunning());
}

TEST(SupervisorTest, AStopWhileAChildStartsIsHandledOnceItsHandlersAreInPlace) {
  // the fake actor takes 300 ms to start before it installs util::OnStopSignal, as a real one
  // loads its libraries and reads its config; both children are stopped during that time
  TempDir dir;
  MakeFakeBin(dir.path() / "bin");
  ::setenv("CHER_FAKE_START_MS", "300", 1);
  Supervisor dut;
  for (const bool held : {true, false}) {
    ChildSpec spec;
    spec.name = held ? "held" : "bare";
    spec.argv = {(dir.path() / "bin" / "cher-actor").string(), "--config",
                 (dir.path() / "config.toml").string(), "--actor-id", held ? "0" : "1"};
    spec.unblocks_stop_signals = held;
    dut.Start(spec);
  }
  ::unsetenv("CHER_FAKE_START_MS");
  dut.StopAll(5.0);
  // blocked until its handlers were in place, the stop is a polite one: exit 0
  EXPECT_EQ(dut.status("held").last_exit_text, "exit 0");
  // without, the same stop kills it
  EXPECT_EQ(dut.status("bare").last_exit_text.rfind("signal 15", 0), 0u)
      << dut.status("bare").last_exit_text;
}

TEST(SupervisorTest, DeadCoordinatorLeavesNoChild) {
  // a stand-in coordinator process supervises two sleepers and reports their pids
  int report[2];
  ASSERT_EQ(::pipe(report), 0);
  const pid_t coordinator = ::fork();
  ASSERT_GE(coordinator, 0);
  if (coordinator == 0) {
    ::close(report[0]);
    Supervisor supervisor;
    supervisor.Start(Sleeper("learner", 1));
    supervisor.Start(Sleeper("actor-0", 1));
    const pid_t pids[2] = {supervisor.status("learner").pid, supervisor.status("actor-0").pid};
    [[maybe_unused]] ssize_t n = ::write(report[1], pids, sizeof pids);
    ::pause();
    ::_exit(0);
  }
  ::close(report[1]);
  pid_t pids[2] = {0, 0};
  ASSERT_EQ(::read(report[0], pids, sizeof pids), static_cast<ssize_t>(sizeof pids));
  ::close(report[0]);
  EXPECT_FALSE(ProcessGone(pids[0]));
  EXPECT_FALSE(ProcessGone(pids[1]));
  ASSERT_EQ(::kill(coordinator, SIGKILL), 0);
  ::waitpid(coordinator, nullptr, 0);
  EXPECT_TRUE(WaitUntil([&] { return ProcessGone(pids[0]) && ProcessGone(pids[1]); }, 5.0))
      << "children " << pids[0] << " and " << pids[1] << " outlived their coordinator";
}

}  // namespace
}  // namespace cher::coordinator
