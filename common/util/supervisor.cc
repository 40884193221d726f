#include "common/util/supervisor.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <iostream>
#include <limits>
#include <thread>

#include "common/util/check.h"

namespace cher {

double MonotonicSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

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

namespace {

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

}  // namespace

Supervisor::~Supervisor() {
  for (Child& child : children_) {
    if (child.status.state == ChildState::kRunning) {
      ::kill(child.status.pid, SIGKILL);
      ::waitpid(child.status.pid, nullptr, 0);
      child.status.state = ChildState::kStopped;
    }
  }
}

void Supervisor::Start(ChildSpec spec) {
  CHER_THROW_UNLESS(!spec.argv.empty() || spec.body, "child '", spec.name,
                    "' has neither a program nor a body");
  for (const Child& child : children_) {
    CHER_THROW_UNLESS(child.spec.name != spec.name, "a child named '", spec.name,
                      "' is already supervised");
  }
  children_.push_back(Child{std::move(spec), {}, false});
  Child& child = children_.back();
  child.status.name = child.spec.name;
  Spawn(&child, child.spec.argv);
}

void Supervisor::Spawn(Child* child, const std::vector<std::string>& argv) {
  // everything the child needs is prepared before fork: no allocation between fork and exec
  std::vector<char*> args;
  for (const std::string& arg : argv) args.push_back(const_cast<char*>(arg.c_str()));
  args.push_back(nullptr);
  const std::string& log = child->spec.log_path;
  sigset_t child_mask;  // what the child starts with: nothing blocked, or the stop signals
  sigemptyset(&child_mask);
  if (child->spec.unblocks_stop_signals) {
    sigaddset(&child_mask, SIGINT);
    sigaddset(&child_mask, SIGTERM);
  }
  if (child->spec.body) {
    // what the parent has buffered is written once, by the parent, not again by the child
    std::cout.flush();
    std::cerr.flush();
  }
  const pid_t parent = ::getpid();
  // The stop signals are blocked across fork, so the child starts with them blocked: one sent
  // right after Start (a stop during start-up) waits, pending, until the child has its own
  // dispositions, instead of meeting the parent's handler or the default action first.
  sigset_t stop_signals, parent_mask;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  ::pthread_sigmask(SIG_BLOCK, &stop_signals, &parent_mask);
  const pid_t pid = ::fork();
  if (pid != 0) ::pthread_sigmask(SIG_SETMASK, &parent_mask, nullptr);
  CHER_THROW_UNLESS(pid >= 0, "fork for '", child->spec.name, "' failed: ", std::strerror(errno));
  if (pid == 0) {
    // die with the coordinator; if it died before prctl took effect, go now
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    // own process group: a terminal's Ctrl-C reaches only the coordinator, which stops us politely
    ::setpgid(0, 0);
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, STDIN_FILENO);
    if (!log.empty()) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        ::dup2(fd, STDOUT_FILENO);
        ::dup2(fd, STDERR_FILENO);
      }
    }
    // signals the coordinator blocks or ignores must not leak into the child
    // the default actions first, then the mask: a stop already pending is delivered to them
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    ::signal(SIGPIPE, SIG_DFL);
    ::sigprocmask(SIG_SETMASK, &child_mask, nullptr);
    if (child->spec.body) RunBodyAndExit(child->spec.body);
    ::execv(args[0], args.data());
    const char* why = std::strerror(errno);
    const char* what = "cher-coordinator: cannot execute ";
    [[maybe_unused]] ssize_t n = ::write(STDERR_FILENO, what, std::strlen(what));
    n = ::write(STDERR_FILENO, args[0], std::strlen(args[0]));
    n = ::write(STDERR_FILENO, ": ", 2);
    n = ::write(STDERR_FILENO, why, std::strlen(why));
    n = ::write(STDERR_FILENO, "\n", 1);
    ::_exit(127);
  }
  child->status.pid = pid;
  child->status.state = ChildState::kRunning;
  child->status.started_at_s = MonotonicSeconds();
  ++child->status.starts;
}

std::optional<ChildEvent> Supervisor::Reap(Child* child, bool block) {
  if (child->status.state != ChildState::kRunning) return std::nullopt;
  int status = 0;
  struct rusage usage {};
  const pid_t got = ::wait4(child->status.pid, &status, block ? 0 : WNOHANG, &usage);
  if (got != child->status.pid) return std::nullopt;
  ChildStatus& s = child->status;
  s.peak_rss_kb = std::max(s.peak_rss_kb, usage.ru_maxrss);
  s.last_status = status;
  s.last_exit_text = DescribeWaitStatus(status);
  ChildEvent event{child->spec.name, s.last_exit_text, false};
  if (child->stopping) {
    s.state = ChildState::kStopped;
    event.what = "stopped (" + s.last_exit_text + ")";
    return event;
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    s.state = ChildState::kFinished;
    return event;
  }
  bool final_code = false;
  if (WIFEXITED(status)) {
    for (int code : child->spec.final_exit_codes) final_code |= WEXITSTATUS(status) == code;
  }
  if (final_code || s.restarts >= child->spec.max_restarts) {
    s.state = ChildState::kFailed;
    event.what += final_code ? " (not restarted: final exit code)"
                             : " (no restart left: " + std::to_string(s.restarts) + " of " +
                                   std::to_string(child->spec.max_restarts) + " used)";
    return event;
  }
  ++s.restarts;
  const std::vector<std::string> argv =
      child->spec.restart_argv ? child->spec.restart_argv() : child->spec.argv;
  Spawn(child, argv.empty() ? child->spec.argv : argv);
  event.restarted = true;
  event.what += ", restarted as pid " + std::to_string(s.pid) + " (" + std::to_string(s.restarts) +
                " of " + std::to_string(child->spec.max_restarts) + ")";
  return event;
}

std::vector<ChildEvent> Supervisor::Poll() {
  std::vector<ChildEvent> events;
  for (Child& child : children_) {
    if (std::optional<ChildEvent> event = Reap(&child, false)) events.push_back(*event);
  }
  return events;
}

bool Supervisor::Signal(const std::string& name, int signal) {
  for (Child& child : children_) {
    if (child.spec.name == name && child.status.state == ChildState::kRunning) {
      return ::kill(child.status.pid, signal) == 0;
    }
  }
  return false;
}

void Supervisor::Stop(const std::string& name, double grace_s, int signal) {
  for (Child& child : children_) {
    if (child.spec.name != name || child.status.state != ChildState::kRunning) continue;
    child.stopping = true;
    ::kill(child.status.pid, signal);
  }
  WaitFor([&name](const std::string& n) { return n == name; }, grace_s);
  for (Child& child : children_) {
    if (child.spec.name != name || child.status.state != ChildState::kRunning) continue;
    ::kill(child.status.pid, SIGKILL);
    Reap(&child, true);
  }
}

void Supervisor::StopAll(double grace_s, int signal) {
  for (Child& child : children_) {
    if (child.status.state != ChildState::kRunning) continue;
    child.stopping = true;
    ::kill(child.status.pid, signal);
  }
  WaitFor([](const std::string&) { return true; }, grace_s);
  for (Child& child : children_) {
    if (child.status.state != ChildState::kRunning) continue;
    ::kill(child.status.pid, SIGKILL);
    Reap(&child, true);
  }
}

bool Supervisor::WaitFor(const std::function<bool(const std::string&)>& which, double timeout_s) {
  const double deadline = MonotonicSeconds() + timeout_s;
  while (true) {
    Poll();
    bool running = false;
    for (const Child& child : children_) {
      running |= which(child.spec.name) && child.status.state == ChildState::kRunning;
    }
    if (!running) return true;
    if (MonotonicSeconds() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

const ChildStatus& Supervisor::status(const std::string& name) const {
  for (const Child& child : children_) {
    if (child.spec.name == name) return child.status;
  }
  throw Error(internal::Concat("no child named '", name, "'"));
}

std::vector<ChildStatus> Supervisor::statuses() const {
  std::vector<ChildStatus> out;
  for (const Child& child : children_) out.push_back(child.status);
  return out;
}

int Supervisor::Run(ChildSpec spec) {
  const std::string name = spec.name;
  Start(std::move(spec));
  WaitFor([&name](const std::string& n) { return n == name; },
          std::numeric_limits<double>::infinity());
  return ExitCodeOf(this->status(name).last_status);
}

bool Supervisor::AnyRunning() const {
  for (const Child& child : children_) {
    if (child.status.state == ChildState::kRunning) return true;
  }
  return false;
}

}  // namespace cher
