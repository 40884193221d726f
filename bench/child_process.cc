#include "bench/child_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "common/util/check.h"

namespace cher::bench {
namespace {

int ExitCode(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

void DieWithParentAfterFork() {
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() == 1) ::_exit(1);
}

}  // namespace

void WriteAll(int fd, const std::string& text) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    CHER_THROW_UNLESS(n > 0, "write to a benchmark child's pipe failed: ", std::strerror(errno));
    done += static_cast<size_t>(n);
  }
}

std::string ReadLineFrom(int fd) {
  std::string line;
  char c = 0;
  for (;;) {
    const ssize_t n = ::read(fd, &c, 1);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0 || c == '\n') return line;
    line += c;
  }
}

ForkedChild::ForkedChild(const Body& body) {
  int down[2], up[2];
  CHER_THROW_UNLESS(::pipe(down) == 0 && ::pipe(up) == 0, "pipe: ", std::strerror(errno));
  pid_ = ::fork();
  CHER_THROW_UNLESS(pid_ >= 0, "fork: ", std::strerror(errno));
  if (pid_ == 0) {
    ::close(down[1]);
    ::close(up[0]);
    DieWithParentAfterFork();
    int code = 1;
    try {
      code = body(down[0], up[1]);
    } catch (const std::exception& e) {
      const std::string line = std::string("cher-bench child: ") + e.what() + "\n";
      [[maybe_unused]] const ssize_t n = ::write(STDERR_FILENO, line.data(), line.size());
    }
    ::_exit(code);
  }
  ::close(down[0]);
  ::close(up[1]);
  to_child_ = down[1];
  from_child_ = up[0];
}

ForkedChild::~ForkedChild() {
  if (pid_ > 0) {
    ::kill(pid_, SIGKILL);
    Wait();
  }
  if (to_child_ >= 0) ::close(to_child_);
  if (from_child_ >= 0) ::close(from_child_);
}

void ForkedChild::Send(const std::string& text) { WriteAll(to_child_, text); }

std::string ForkedChild::ReadLine() { return ReadLineFrom(from_child_); }

int ForkedChild::Wait() {
  if (pid_ <= 0) return -1;
  int status = 0;
  while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  pid_ = -1;
  return ExitCode(status);
}

int RunProgram(const std::vector<std::string>& argv, const std::string& log_path) {
  CHER_THROW_UNLESS(!argv.empty(), "RunProgram needs a program");
  const int log = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  CHER_THROW_UNLESS(log >= 0, "cannot open ", log_path, ": ", std::strerror(errno));
  std::vector<char*> args;
  for (const std::string& arg : argv) args.push_back(const_cast<char*>(arg.c_str()));
  args.push_back(nullptr);
  const pid_t pid = ::fork();
  CHER_THROW_UNLESS(pid >= 0, "fork: ", std::strerror(errno));
  if (pid == 0) {
    DieWithParentAfterFork();
    ::dup2(log, STDOUT_FILENO);
    ::dup2(log, STDERR_FILENO);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  ::close(log);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return ExitCode(status);
}

}  // namespace cher::bench
