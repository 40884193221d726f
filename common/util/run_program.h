#pragma once
/// @file
/// The one way cher starts another program: an argument vector handed to execv, never a command
/// line for a shell, so a path or a name a user gives (quotes, spaces, `$()`, newlines and all)
/// reaches the program as one argument and nothing else runs. The child's standard input is
/// /dev/null or a pipe this process writes (ffmpeg's frames); its standard output and error are
/// appended to a file or captured; its exit status is returned; it dies with its parent
/// (PR_SET_PDEATHSIG) in a process group of its own. `RunProgram` runs a tool to its end (gnuplot,
/// SUMO's netconvert), `ProgramPipe` feeds one, and the `Supervisor` starts every supervised
/// child (a run's processes, a sweep's runs, a benchmark's programs) through the same start.

#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace cher {

/// The exit code of a raw wait status, or 128 + the signal that ended the process.
int ExitCodeOf(int status);

/// "exit 1", "signal 9 (Killed)" for a raw wait status.
std::string DescribeWaitStatus(int status);

/// The path of program `name`: `name` itself when it holds a '/', else the first executable
/// `DIR/name` of the PATH environment variable. nullopt when there is none.
std::optional<std::string> FindProgram(const std::string& name);

/// One program to start.
struct ProgramSpec {
  /// The program and its arguments, each handed to the program as it is. argv[0] is a path, or
  /// a bare name looked up on PATH (FindProgram).
  std::vector<std::string> argv;
  /// The child's working directory; "" keeps this process's.
  std::string working_dir;
  /// Standard output and error are appended to this file (created 0644 when absent); "" captures
  /// them into ProgramResult::output.
  std::string output_path;
};

/// How a program ended.
struct ProgramResult {
  int wait_status = 0;  ///< the raw wait status
  int exit_code = 0;    ///< ExitCodeOf(wait_status)
  /// Its standard output and error when they were captured: the last kMaxCapturedBytes.
  std::string output;
  /// Whether it exited 0.
  bool ok() const { return exit_code == 0; }
  /// "exit 1", "signal 9 (Killed)".
  std::string Describe() const { return DescribeWaitStatus(wait_status); }
};

/// How much of a program's captured output is kept: its end, where the reason for a failure is.
inline constexpr size_t kMaxCapturedBytes = 64 * 1024;

/// Runs `spec` to its end, its standard input /dev/null. Waits without a timeout.
/// @returns how it ended (a non-zero exit is a result, not an error).
/// @throws cher::Error when the program is not found or cannot be executed, or the output file
/// cannot be opened.
ProgramResult RunProgram(const ProgramSpec& spec);

/// A started program reading what this process writes to its standard input. Create, write and
/// finish it on one thread: the child dies when the thread that started it ends.
class ProgramPipe {
 public:
  /// Starts `spec`. @throws cher::Error as RunProgram does.
  explicit ProgramPipe(const ProgramSpec& spec);
  /// When not finished: closes the pipe, kills the program (SIGKILL) and reaps it.
  ~ProgramPipe();
  ProgramPipe(const ProgramPipe&) = delete;
  ProgramPipe& operator=(const ProgramPipe&) = delete;

  /// Writes all of `bytes` to the program's standard input. @returns false, without a SIGPIPE,
  /// when it no longer reads them (it exited or closed its input): Finish() then says why.
  bool Write(std::span<const uint8_t> bytes);

  /// Closes its standard input and waits for its end. @pre not finished yet.
  ProgramResult Finish();

  /// The program's process id.
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = 0;
  int stdin_fd_ = -1;
  int output_fd_ = -1;  // the captured output, when not to a file
  bool finished_ = false;
};

namespace internal {

/// Everything a child needs, prepared before fork: between fork and exec the child makes system
/// calls only (a multi-threaded parent's child may not allocate).
struct ChildLaunch {
  std::vector<char*> argv;  ///< null-terminated; argv[0] is the path to execute
  /// Instead of a program: a function the forked child runs, exiting with what it returns (1
  /// when it throws).
  const std::function<int()>* body = nullptr;
  const char* working_dir = nullptr;  ///< chdir there first (nullptr: stay)
  int stdin_fd = -1;                  ///< onto standard input; -1: /dev/null
  int output_fd = -1;                 ///< onto standard output and error; -1: see log_path
  /// Opened in the child (appending) for standard output and error when output_fd is -1;
  /// nullptr or "" leaves them this process's.
  const char* log_path = nullptr;
  /// Start with SIGINT, SIGTERM and SIGHUP blocked: for cher programs, which unblock them once
  /// their handlers are in place (util::OnStopSignal).
  bool stop_signals_blocked = false;
  /// The write end of a close-on-exec pipe: a failed exec writes its errno there (nothing is
  /// written when exec succeeds). -1: a failed exec says so on standard error and exits 127.
  int exec_error_fd = -1;
};

/// Forks and starts `launch`: the child dies with this thread (PR_SET_PDEATHSIG, SIGKILL), in
/// a process group of its own, with SIGINT, SIGTERM, SIGHUP (unless ignored) and SIGPIPE at
/// their default actions. The stop signals stay blocked in this process across the fork, so one
/// sent right after it waits in the child for the child's own dispositions.
/// @returns the child's pid. @throws cher::Error when fork fails.
pid_t ForkChild(const ChildLaunch& launch);

}  // namespace internal
}  // namespace cher
