#pragma once
/// @file
/// Child processes for the multi-process suites (transport, e2e): a forked function talking to
/// its parent over pipes, run by the Supervisor (common/util/supervisor.h) like every other
/// child process of cher.

#include <sys/types.h>

#include <functional>
#include <string>
#include <vector>

#include "common/util/supervisor.h"

namespace cher::bench {

/// A forked child running a function, with a pipe each way. Fork before the parent starts any
/// thread (or opens LCM): the child starts from a copy of a single-threaded process.
class ForkedChild {
 public:
  /// The child's body: reads its parent's messages from `from_parent`, writes to `to_parent`,
  /// and returns its exit code. It dies with the parent.
  using Body = std::function<int(int from_parent, int to_parent)>;

  /// Forks and runs `body` in the child. @throws cher::Error when fork or pipe fails.
  explicit ForkedChild(const Body& body);
  /// Kills (SIGKILL) and reaps the child if it is still running.
  ~ForkedChild();
  ForkedChild(const ForkedChild&) = delete;
  ForkedChild& operator=(const ForkedChild&) = delete;

  /// Writes `text` to the child.
  void Send(const std::string& text);
  /// Reads one '\n'-terminated line from the child (without the '\n'); "" when it closed.
  std::string ReadLine();
  /// Waits for the child's exit; returns its exit code (128 + signal when killed).
  int Wait();

 private:
  Supervisor supervisor_;
  int to_child_ = -1;
  int from_child_ = -1;
  std::string buffered_;
};

/// Writes all of `text` to `fd`. @throws cher::Error on a write error.
void WriteAll(int fd, const std::string& text);

/// Reads one '\n'-terminated line from `fd` ("" at end of file).
std::string ReadLineFrom(int fd);

}  // namespace cher::bench
