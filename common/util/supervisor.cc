#include "common/util/supervisor.h"

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <limits>
#include <thread>

#include "common/util/check.h"

namespace cher {

double MonotonicSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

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
  internal::ChildLaunch launch;
  for (const std::string& arg : argv) launch.argv.push_back(const_cast<char*>(arg.c_str()));
  launch.argv.push_back(nullptr);
  if (child->spec.body) launch.body = &child->spec.body;
  launch.log_path = child->spec.log_path.c_str();
  launch.stop_signals_blocked = child->spec.unblocks_stop_signals;
  const pid_t pid = internal::ForkChild(launch);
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
