#include "common/util/process.h"

#include <sys/prctl.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <random>

namespace cher {
namespace {

void (*g_request_stop)() = nullptr;

extern "C" void HandleStopSignal(int) {
  if (g_request_stop) g_request_stop();
}

volatile sig_atomic_t g_scoped_stop = 0;

extern "C" void RaiseScopedStop(int signal) {
  if (g_scoped_stop == 0) g_scoped_stop = signal;
}

// whether SIGHUP is ignored now: a process started by nohup keeps ignoring it
bool HangupIgnored() {
  struct sigaction current {};
  return ::sigaction(SIGHUP, nullptr, &current) == 0 && current.sa_handler == SIG_IGN;
}

}  // namespace

void DieWithParent() {
  const pid_t parent = getppid();
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  // the parent may have died before the prctl: then we were reparented already
  if (getppid() != parent) std::_Exit(1);
}

void OnStopSignal(void (*request_stop)()) {
  g_request_stop = request_stop;
  struct sigaction action {};
  action.sa_handler = HandleStopSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  // a hangup (the terminal closed, the ssh session dropped) is a stop like SIGTERM
  if (!HangupIgnored()) sigaction(SIGHUP, &action, nullptr);
  // a supervisor starts cher processes with these blocked (ChildSpec::unblocks_stop_signals): one
  // that came while this process started is delivered now, to the handler
  sigset_t stop;
  sigemptyset(&stop);
  sigaddset(&stop, SIGINT);
  sigaddset(&stop, SIGTERM);
  sigaddset(&stop, SIGHUP);
  sigprocmask(SIG_UNBLOCK, &stop, nullptr);
}

ScopedStopSignals::ScopedStopSignals() {
  g_scoped_stop = 0;
  struct sigaction action {};
  action.sa_handler = RaiseScopedStop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, &old_int_);
  sigaction(SIGTERM, &action, &old_term_);
  hup_handled_ = !HangupIgnored();
  if (hup_handled_) sigaction(SIGHUP, &action, &old_hup_);
}

ScopedStopSignals::~ScopedStopSignals() {
  sigaction(SIGINT, &old_int_, nullptr);
  sigaction(SIGTERM, &old_term_, nullptr);
  if (hup_handled_) sigaction(SIGHUP, &old_hup_, nullptr);
}

bool ScopedStopSignals::requested() { return g_scoped_stop != 0; }

int ScopedStopSignals::signal_number() { return g_scoped_stop; }

int64_t NowUtime() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

int64_t NewIncarnation() {
  std::random_device device;
  const uint64_t high = device(), low = device();
  const int64_t id = static_cast<int64_t>(((high << 32) | low) & 0x7fffffffffffffffULL);
  return id == 0 ? 1 : id;
}

double ResidentMb() {
  std::ifstream statm("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  statm >> pages_total >> pages_resident;
  return static_cast<double>(pages_resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) /
         (1024.0 * 1024.0);
}

double ProcessCpuSeconds() {
  timespec t{};
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

std::string HostName() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0) return "unknown";
  return name;
}

}  // namespace cher
