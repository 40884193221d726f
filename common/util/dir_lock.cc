#include "common/util/dir_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>

#include "common/util/check.h"
#include "common/util/process.h"

namespace cher {
namespace {

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return buffer;
}

}  // namespace

std::string DescribeHolder(const LockHolder& holder) {
  return "pid " + std::to_string(holder.pid) + " on host " + holder.host + " (" + holder.role +
         ", since " + holder.since + ")";
}

std::optional<LockHolder> DirectoryLock::ReadHolder(const std::string& lock_path) {
  std::ifstream in(lock_path);
  if (!in.good()) return std::nullopt;
  LockHolder holder;
  std::string line;
  while (std::getline(in, line)) {
    const size_t eq = line.find('=');
    if (eq == std::string::npos) continue;
    const std::string key = line.substr(0, eq), value = line.substr(eq + 1);
    if (key == "pid") {
      try {
        holder.pid = std::stoll(value);
      } catch (const std::exception&) {
        return std::nullopt;
      }
    } else if (key == "host") {
      holder.host = value;
    } else if (key == "role") {
      holder.role = value;
    } else if (key == "since") {
      holder.since = value;
    }
  }
  if (holder.pid <= 0) return std::nullopt;
  return holder;
}

bool DirectoryLock::IsHeld(const std::string& lock_path) {
  const int fd = ::open(lock_path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool free = ::flock(fd, LOCK_SH | LOCK_NB) == 0;
  ::close(fd);  // also drops the shared lock just taken
  return !free;
}

DirectoryLock DirectoryLock::Acquire(const std::string& lock_path, const std::string& role) {
  return Take(lock_path, role, /*wait=*/false);
}

DirectoryLock DirectoryLock::AcquireWaiting(const std::string& lock_path, const std::string& role) {
  return Take(lock_path, role, /*wait=*/true);
}

DirectoryLock DirectoryLock::Take(const std::string& lock_path, const std::string& role,
                                  bool wait) {
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  CHER_THROW_UNLESS(fd >= 0, "cannot open lock file ", lock_path, ": ", std::strerror(errno));
  int taken = 0;
  do {
    taken = ::flock(fd, LOCK_EX | (wait ? 0 : LOCK_NB));
  } while (taken != 0 && wait && errno == EINTR);
  if (taken != 0) {
    const int error = errno;
    ::close(fd);
    CHER_THROW_UNLESS(error != EWOULDBLOCK, lock_path, " is held by ",
                      ReadHolder(lock_path) ? DescribeHolder(*ReadHolder(lock_path))
                                            : std::string("another process"),
                      ": a directory has one writer at a time");
    CHER_THROW_UNLESS(false, "cannot lock ", lock_path, ": ", std::strerror(error));
  }
  // ours now, whoever held it before: the text names us
  std::ostringstream text;
  text << "pid=" << ::getpid() << "\nhost=" << HostName() << "\nrole=" << role
       << "\nsince=" << UtcNow() << "\n";
  const std::string bytes = text.str();
  const bool written = ::ftruncate(fd, 0) == 0 && ::pwrite(fd, bytes.data(), bytes.size(), 0) ==
                                                      static_cast<ssize_t>(bytes.size());
  if (!written) {
    const int error = errno;
    ::close(fd);
    CHER_THROW_UNLESS(false, "cannot write lock file ", lock_path, ": ", std::strerror(error));
  }
  return DirectoryLock(fd, lock_path);
}

DirectoryLock::DirectoryLock(DirectoryLock&& other) noexcept
    : fd_(other.fd_), path_(std::move(other.path_)) {
  other.fd_ = -1;
}

DirectoryLock& DirectoryLock::operator=(DirectoryLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.fd_;
    path_ = std::move(other.path_);
    other.fd_ = -1;
  }
  return *this;
}

DirectoryLock::~DirectoryLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace cher
