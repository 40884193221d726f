#include "common/util/run_program.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <iostream>
#include <sstream>

#include "common/util/check.h"

namespace cher {
namespace {

// what a failed start tells the parent through ChildLaunch::exec_error_fd
enum class StartStage : int { kChdir = 1, kExec = 2 };

void CloseFd(int* fd) {
  if (*fd >= 0) ::close(*fd);
  *fd = -1;
}

int WaitForChild(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return 0;
  }
  return status;
}

// the end of what the child wrote into the captured output
std::string ReadCaptured(int fd) {
  struct stat st {};
  if (fd < 0 || ::fstat(fd, &st) != 0 || st.st_size <= 0) return {};
  const off_t size = st.st_size;
  const off_t from = size > static_cast<off_t>(kMaxCapturedBytes)
                         ? size - static_cast<off_t>(kMaxCapturedBytes)
                         : 0;
  std::string text(static_cast<size_t>(size - from), '\0');
  size_t got = 0;
  while (got < text.size()) {
    const ssize_t n = ::pread(fd, text.data() + got, text.size() - got, from + got);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += static_cast<size_t>(n);
  }
  text.resize(got);
  return text;
}

[[noreturn]] void RunBodyAndExit(const std::function<int()>& body) {
  int code = 1;
  try {
    code = body();
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
  } catch (...) {
  }
  std::cout.flush();
  std::cerr.flush();
  ::_exit(code);
}

void WriteAll(int fd, const char* text) {
  size_t left = std::strlen(text);
  while (left > 0) {
    const ssize_t n = ::write(fd, text, left);
    if (n <= 0) return;
    text += n;
    left -= static_cast<size_t>(n);
  }
}

// a failed start in the child: told to the parent, or on standard error; never returns
[[noreturn]] void FailStart(const internal::ChildLaunch& launch, StartStage stage, int error) {
  if (launch.exec_error_fd >= 0) {
    const int message[2] = {static_cast<int>(stage), error};
    [[maybe_unused]] const ssize_t n = ::write(launch.exec_error_fd, message, sizeof message);
  } else {
    WriteAll(STDERR_FILENO, stage == StartStage::kChdir ? "cher: cannot enter "
                                                        : "cher: cannot "
                                                          "execute ");
    WriteAll(STDERR_FILENO, stage == StartStage::kChdir ? launch.working_dir : launch.argv[0]);
    WriteAll(STDERR_FILENO, ": ");
    WriteAll(STDERR_FILENO, std::strerror(error));
    WriteAll(STDERR_FILENO, "\n");
  }
  ::_exit(127);
}

void SetDefault(int signal) {
  struct sigaction action {};
  action.sa_handler = SIG_DFL;
  sigemptyset(&action.sa_mask);
  ::sigaction(signal, &action, nullptr);
}

// A started program: its pid and this process's ends of its pipes.
struct Started {
  pid_t pid = 0;
  int stdin_fd = -1;
  int output_fd = -1;
};

Started StartProgram(const ProgramSpec& spec, bool stdin_pipe) {
  CHER_THROW_UNLESS(!spec.argv.empty() && !spec.argv[0].empty(), "no program to run");
  const std::optional<std::string> path = FindProgram(spec.argv[0]);
  CHER_THROW_UNLESS(
      path.has_value(), "cannot run ", spec.argv[0],
      spec.argv[0].find('/') == std::string::npos ? ": it is not on PATH" : ": no such executable");
  int output_fd = -1, stdin_pipe_fds[2] = {-1, -1}, error_pipe[2] = {-1, -1};
  auto close_all = [&] {
    CloseFd(&output_fd);
    CloseFd(&stdin_pipe_fds[0]);
    CloseFd(&stdin_pipe_fds[1]);
    CloseFd(&error_pipe[0]);
    CloseFd(&error_pipe[1]);
  };
  // where its output goes: a file, or an anonymous one read back at the end (a pipe would need
  // a reader while this process writes the child's input)
  if (spec.output_path.empty()) {
    output_fd = ::memfd_create("cher-program-output", MFD_CLOEXEC);
    CHER_THROW_UNLESS(output_fd >= 0, "cannot capture the output of ", spec.argv[0], ": ",
                      std::strerror(errno));
  } else {
    output_fd = ::open(spec.output_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    CHER_THROW_UNLESS(output_fd >= 0, "cannot open ", spec.output_path, " for the output of ",
                      spec.argv[0], ": ", std::strerror(errno));
  }
  if (stdin_pipe && ::pipe2(stdin_pipe_fds, O_CLOEXEC) != 0) {
    const int error = errno;
    close_all();
    CHER_THROW_UNLESS(false, "cannot make a pipe to ", spec.argv[0], ": ", std::strerror(error));
  }
  if (::pipe2(error_pipe, O_CLOEXEC) != 0) {
    const int error = errno;
    close_all();
    CHER_THROW_UNLESS(false, "cannot make a pipe to ", spec.argv[0], ": ", std::strerror(error));
  }
  internal::ChildLaunch launch;
  launch.argv.push_back(const_cast<char*>(path->c_str()));
  for (size_t i = 1; i < spec.argv.size(); ++i) {
    launch.argv.push_back(const_cast<char*>(spec.argv[i].c_str()));
  }
  launch.argv.push_back(nullptr);
  if (!spec.working_dir.empty()) launch.working_dir = spec.working_dir.c_str();
  launch.stdin_fd = stdin_pipe_fds[0];
  launch.output_fd = output_fd;
  launch.exec_error_fd = error_pipe[1];
  Started started;
  try {
    started.pid = internal::ForkChild(launch);
  } catch (...) {
    close_all();
    throw;
  }
  CloseFd(&stdin_pipe_fds[0]);
  CloseFd(&error_pipe[1]);
  // nothing comes through the error pipe once exec has closed it: then the program runs
  int message[2] = {0, 0};
  ssize_t n = 0;
  do {
    n = ::read(error_pipe[0], message, sizeof message);
  } while (n < 0 && errno == EINTR);
  CloseFd(&error_pipe[0]);
  if (n == static_cast<ssize_t>(sizeof message)) {
    WaitForChild(started.pid);
    close_all();
    const bool chdir_failed = message[0] == static_cast<int>(StartStage::kChdir);
    CHER_THROW_UNLESS(false, "cannot run ", *path,
                      chdir_failed ? " in " + spec.working_dir : std::string(), ": ",
                      std::strerror(message[1]));
  }
  if (!spec.output_path.empty()) CloseFd(&output_fd);  // the child holds the file
  started.stdin_fd = stdin_pipe_fds[1];
  started.output_fd = output_fd;
  return started;
}

}  // namespace

int ExitCodeOf(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

std::string DescribeWaitStatus(int status) {
  if (WIFEXITED(status)) return "exit " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const char* name = ::strsignal(sig);
    return "signal " + std::to_string(sig) + (name ? std::string(" (") + name + ")" : "");
  }
  return "status " + std::to_string(status);
}

std::optional<std::string> FindProgram(const std::string& name) {
  auto executable = [](const std::string& path) {
    struct stat st {};
    return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) &&
           ::access(path.c_str(), X_OK) == 0;
  };
  if (name.empty()) return std::nullopt;
  if (name.find('/') != std::string::npos) {
    return executable(name) ? std::optional<std::string>(name) : std::nullopt;
  }
  const char* path_env = std::getenv("PATH");
  std::stringstream dirs(path_env != nullptr ? path_env : "/usr/local/bin:/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (!dir.empty() && executable(dir + "/" + name)) return dir + "/" + name;
  }
  return std::nullopt;
}

ProgramResult RunProgram(const ProgramSpec& spec) {
  Started started = StartProgram(spec, /*stdin_pipe=*/false);
  ProgramResult result;
  result.wait_status = WaitForChild(started.pid);
  result.exit_code = ExitCodeOf(result.wait_status);
  result.output = ReadCaptured(started.output_fd);
  CloseFd(&started.output_fd);
  return result;
}

ProgramPipe::ProgramPipe(const ProgramSpec& spec) {
  const Started started = StartProgram(spec, /*stdin_pipe=*/true);
  pid_ = started.pid;
  stdin_fd_ = started.stdin_fd;
  output_fd_ = started.output_fd;
}

ProgramPipe::~ProgramPipe() {
  if (finished_) return;
  CloseFd(&stdin_fd_);
  ::kill(pid_, SIGKILL);
  WaitForChild(pid_);
  CloseFd(&output_fd_);
}

bool ProgramPipe::Write(std::span<const uint8_t> bytes) {
  if (finished_ || stdin_fd_ < 0) return false;
  // a reader that is gone makes write() fail with EPIPE and raise SIGPIPE on this thread, whose
  // default action ends the process: the signal is blocked here and taken back if it came
  sigset_t pipe_signal, before;
  sigemptyset(&pipe_signal);
  sigaddset(&pipe_signal, SIGPIPE);
  ::pthread_sigmask(SIG_BLOCK, &pipe_signal, &before);
  const uint8_t* at = bytes.data();
  size_t left = bytes.size();
  bool ok = true;
  while (left > 0) {
    const ssize_t n = ::write(stdin_fd_, at, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ok = false;
      break;
    }
    at += n;
    left -= static_cast<size_t>(n);
  }
  if (!ok) {
    const struct timespec now {};
    while (::sigtimedwait(&pipe_signal, nullptr, &now) == SIGPIPE) {
    }
    CloseFd(&stdin_fd_);  // it reads no more: Finish() says why
  }
  ::pthread_sigmask(SIG_SETMASK, &before, nullptr);
  return ok;
}

ProgramResult ProgramPipe::Finish() {
  CHER_DEMAND(!finished_);
  CloseFd(&stdin_fd_);
  ProgramResult result;
  result.wait_status = WaitForChild(pid_);
  result.exit_code = ExitCodeOf(result.wait_status);
  result.output = ReadCaptured(output_fd_);
  CloseFd(&output_fd_);
  finished_ = true;
  return result;
}

namespace internal {

pid_t ForkChild(const ChildLaunch& launch) {
  CHER_DEMAND(launch.body != nullptr ||
              (launch.argv.size() >= 2 && launch.argv.front() && !launch.argv.back()));
  sigset_t child_mask;  // what the child starts with: nothing blocked, or the stop signals
  sigemptyset(&child_mask);
  if (launch.stop_signals_blocked) {
    sigaddset(&child_mask, SIGINT);
    sigaddset(&child_mask, SIGTERM);
    sigaddset(&child_mask, SIGHUP);
  }
  if (launch.body != nullptr) {
    // what the parent has buffered is written once, by the parent, not again by the child
    std::cout.flush();
    std::cerr.flush();
  }
  const pid_t parent = ::getpid();
  // The stop signals are blocked across fork, so the child starts with them blocked: one sent
  // right after the start waits, pending, until the child has its own dispositions, instead of
  // meeting the parent's handler or the default action first.
  sigset_t stop_signals, parent_mask;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGHUP);
  ::pthread_sigmask(SIG_BLOCK, &stop_signals, &parent_mask);
  const pid_t pid = ::fork();
  if (pid != 0) {
    const int error = errno;
    ::pthread_sigmask(SIG_SETMASK, &parent_mask, nullptr);
    const char* what = launch.body != nullptr ? "a forked body" : launch.argv[0];
    CHER_THROW_UNLESS(pid > 0, "fork for ", what, " failed: ", std::strerror(error));
    return pid;
  }
  // the child: system calls only from here to exec
  // die with the parent; if it died before prctl took effect, go now
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != parent) ::_exit(127);
  // own process group: a terminal's Ctrl-C reaches only the parent, which stops us politely
  ::setpgid(0, 0);
  if (launch.stdin_fd >= 0) {
    ::dup2(launch.stdin_fd, STDIN_FILENO);
  } else {
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, STDIN_FILENO);
  }
  int output_fd = launch.output_fd;
  if (output_fd < 0 && launch.log_path != nullptr && launch.log_path[0] != '\0') {
    output_fd = ::open(launch.log_path, O_WRONLY | O_CREAT | O_APPEND, 0644);
  }
  if (output_fd >= 0) {
    ::dup2(output_fd, STDOUT_FILENO);
    ::dup2(output_fd, STDERR_FILENO);
  }
  if (launch.working_dir != nullptr && ::chdir(launch.working_dir) != 0) {
    FailStart(launch, StartStage::kChdir, errno);
  }
  // signals the parent handles or ignores must not leak into the child: the default actions
  // first, then the mask, so a stop already pending is delivered to them. An ignored SIGHUP
  // (nohup) stays ignored.
  SetDefault(SIGINT);
  SetDefault(SIGTERM);
  SetDefault(SIGPIPE);
  struct sigaction hangup {};
  if (::sigaction(SIGHUP, nullptr, &hangup) == 0 && hangup.sa_handler != SIG_IGN) {
    SetDefault(SIGHUP);
  }
  ::sigprocmask(SIG_SETMASK, &child_mask, nullptr);
  if (launch.body != nullptr) {
    if (launch.exec_error_fd >= 0) ::close(launch.exec_error_fd);
    RunBodyAndExit(*launch.body);
  }
  ::execv(launch.argv[0], launch.argv.data());
  FailStart(launch, StartStage::kExec, errno);
}

}  // namespace internal
}  // namespace cher
