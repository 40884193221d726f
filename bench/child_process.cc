#include "bench/child_process.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <limits>

#include "common/util/check.h"

namespace cher::bench {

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
  ChildSpec spec;
  spec.name = "child";
  spec.body = [&body, down, up] {
    ::close(down[1]);
    ::close(up[0]);
    try {
      return body(down[0], up[1]);
    } catch (const std::exception& e) {
      std::cerr << "cher-bench child: " << e.what() << "\n";
      return 1;
    }
  };
  supervisor_.Start(std::move(spec));
  ::close(down[0]);
  ::close(up[1]);
  to_child_ = down[1];
  from_child_ = up[0];
}

ForkedChild::~ForkedChild() {
  // the supervisor kills and reaps the child if it still runs
  if (to_child_ >= 0) ::close(to_child_);
  if (from_child_ >= 0) ::close(from_child_);
}

void ForkedChild::Send(const std::string& text) { WriteAll(to_child_, text); }

std::string ForkedChild::ReadLine() { return ReadLineFrom(from_child_); }

int ForkedChild::Wait() {
  supervisor_.WaitFor([](const std::string&) { return true; },
                      std::numeric_limits<double>::infinity());
  return ExitCodeOf(supervisor_.status("child").last_status);
}

}  // namespace cher::bench
