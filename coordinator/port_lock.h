#pragma once
/// @file
/// Host-wide ownership of LCM ports (DESIGN.md §2). LCM 1.3.1 binds its receive socket to
/// INADDR_ANY:port with SO_REUSEADDR, so a bind never fails and cannot tell a free port; instead
/// every coordinator takes an exclusive flock on <dir>/<port>.lock and holds it for its run's life.
/// The kernel drops the lock when the holder dies, so a crashed run frees its port.

#include <optional>
#include <string>

namespace cher::coordinator {

/// The default lock directory, shared by every user of the host.
inline constexpr const char* kPortLockDir = "/tmp/cher-lcm-ports";

/// An exclusive lock on one port; released when destroyed.
class PortLock {
 public:
  /// Takes the first port in [first_port, first_port + count) whose lock is free.
  /// @returns nullopt when every port in the range is held.
  /// @throws cher::Error when the lock directory cannot be created or a lock file opened.
  static std::optional<PortLock> Acquire(int first_port, int count,
                                         const std::string& dir = kPortLockDir);

  PortLock(PortLock&& other) noexcept;
  PortLock& operator=(PortLock&& other) noexcept;
  PortLock(const PortLock&) = delete;
  PortLock& operator=(const PortLock&) = delete;
  ~PortLock();

  /// The port held.
  int port() const { return port_; }
  /// The lock file's path.
  const std::string& path() const { return path_; }

 private:
  PortLock(int fd, int port, std::string path) : fd_(fd), port_(port), path_(std::move(path)) {}

  int fd_ = -1;
  int port_ = 0;
  std::string path_;
};

/// The port of a `udpm://ADDR:PORT?...` URL. @throws cher::Error for another form.
int UrlPort(const std::string& url);

/// `url` with its port replaced by `port`, options kept. @throws cher::Error for a non-udpm URL.
std::string UrlWithPort(const std::string& url, int port);

}  // namespace cher::coordinator
