#pragma once
/// @file
/// Process lifecycle shared by every cher binary: die with the parent, and turn SIGINT, SIGTERM
/// and SIGHUP (a closed terminal, a dropped ssh session) into a stop request.

#include <signal.h>

#include <cstdint>
#include <string>

namespace cher {

/// Exit codes every cher process shares, so a supervisor can tell a failure a restart may cure
/// (1: a crash, a lost connection) from one that will recur.
inline constexpr int kExitFailure = 1;
/// Bad arguments or config.
inline constexpr int kExitUsage = 2;
/// A start that will fail again the same way: no usable checkpoint, a bad transfer file, no
/// multicast route, a run directory held by another process, a damaged journal.
inline constexpr int kExitWillRecur = 3;

/// Makes the kernel send SIGTERM to this process when its parent dies (PR_SET_PDEATHSIG), and
/// exits at once if the parent is already gone.
void DieWithParent();

/// Calls `request_stop` (which must only set a flag) on SIGINT, SIGTERM and SIGHUP, and unblocks
/// them (a supervisor blocks them while its child starts: one that came meanwhile is handled
/// now). A SIGHUP this process was started ignoring (nohup) stays ignored.
void OnStopSignal(void (*request_stop)());

/// While an instance lives, SIGINT, SIGTERM and SIGHUP only raise a flag (requested()), and the
/// handlers they replaced come back when it goes; an ignored SIGHUP (nohup) stays ignored. For
/// loops that stop their children before they stop themselves: the coordinator's train and
/// sweep, the live view. Not nested within one thread of control: each new instance clears the
/// flag.
class ScopedStopSignals {
 public:
  ScopedStopSignals();
  ~ScopedStopSignals();
  ScopedStopSignals(const ScopedStopSignals&) = delete;
  ScopedStopSignals& operator=(const ScopedStopSignals&) = delete;

  /// Whether SIGINT, SIGTERM or SIGHUP arrived since the newest instance was made.
  static bool requested();
  /// The first of them that arrived (SIGINT, SIGTERM or SIGHUP), 0 when none did.
  static int signal_number();

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
  struct sigaction old_hup_ {};
  bool hup_handled_ = false;
};

/// Microseconds since the Unix epoch (the `utime` of every message).
int64_t NowUtime();

/// A random, positive 64-bit id for one process start (an incarnation), from the operating
/// system's entropy.
int64_t NewIncarnation();

/// This process's resident memory in MiB (from /proc/self/statm).
double ResidentMb();

/// The CPU time this process has used, user and system, over all its threads, in seconds.
double ProcessCpuSeconds();

/// The host's name, or "unknown".
std::string HostName();

}  // namespace cher
