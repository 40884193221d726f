// Tests common/util/process.cc: SIGHUP (a closed terminal, a dropped ssh session) is a stop like
// SIGTERM for a process's handler and for ScopedStopSignals, and stays ignored under nohup.
#include "common/util/process.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

namespace cher {
namespace {

volatile sig_atomic_t g_stopped = 0;
void RequestStop() { g_stopped = 1; }

// runs `body` in a forked child: @returns its raw wait status
template <typename Body>
int InChild(Body body) {
  const pid_t pid = ::fork();
  if (pid == 0) ::_exit(body());
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

// waits up to a second for the flag
bool Stopped() {
  for (int i = 0; i < 100 && !g_stopped; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return g_stopped != 0;
}

TEST(ProcessTest, AHangupIsAStopForTheHandlerOfOnStopSignal) {
  const int status = InChild([] {
    ::signal(SIGHUP, SIG_DFL);
    // blocked, as a supervisor starts a cher process: it waits for the handler
    sigset_t hup;
    sigemptyset(&hup);
    sigaddset(&hup, SIGHUP);
    sigprocmask(SIG_BLOCK, &hup, nullptr);
    ::kill(::getpid(), SIGHUP);
    OnStopSignal(&RequestStop);
    return Stopped() ? 0 : 7;
  });
  ASSERT_TRUE(WIFEXITED(status)) << "ended by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(ProcessTest, AHangupIsAStopForScopedStopSignalsAndItsHandlerComesBack) {
  const int status = InChild([] {
    ::signal(SIGHUP, SIG_DFL);
    {
      const ScopedStopSignals signals;
      ::kill(::getpid(), SIGHUP);
      for (int i = 0; i < 100 && !ScopedStopSignals::requested(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      if (!ScopedStopSignals::requested()) return 7;
      if (ScopedStopSignals::signal_number() != SIGHUP) return 8;
    }
    // the default action is back once the instance is gone
    struct sigaction now {};
    ::sigaction(SIGHUP, nullptr, &now);
    return now.sa_handler == SIG_DFL ? 0 : 9;
  });
  ASSERT_TRUE(WIFEXITED(status)) << "ended by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(ProcessTest, AnIgnoredHangupStaysIgnored) {
  // nohup starts a process with SIGHUP ignored: a hangup must not stop it
  const int status = InChild([] {
    ::signal(SIGHUP, SIG_IGN);
    OnStopSignal(&RequestStop);
    const ScopedStopSignals signals;
    ::kill(::getpid(), SIGHUP);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return g_stopped || ScopedStopSignals::requested() ? 7 : 0;
  });
  ASSERT_TRUE(WIFEXITED(status)) << "ended by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

}  // namespace
}  // namespace cher
