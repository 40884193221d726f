#pragma once
/// @file
/// One writer per directory: an exclusive flock on a lock file inside it (a run directory's
/// `run.lock`, a sweep directory's `sweep.lock`), held for the writer's life. The file names the
/// holder (pid, host, role, since), so a refusal can say who. The kernel drops the lock when the
/// holder dies, so a stale lock of a dead process is simply taken over (and its text rewritten).

#include <cstdint>
#include <optional>
#include <string>

namespace cher {

/// What a lock file says of its holder.
struct LockHolder {
  int64_t pid = 0;
  std::string host;
  std::string role;   ///< "cher-coordinator train", "cher-learner", "cher-coordinator sweep"
  std::string since;  ///< UTC, ISO 8601
};

/// An exclusive lock on one lock file; released when destroyed.
class DirectoryLock {
 public:
  /// Takes the lock at `lock_path` (creating the file) for `role`.
  /// @throws cher::Error naming the holder when another process holds it, or when the file
  /// cannot be created or locked.
  static DirectoryLock Acquire(const std::string& lock_path, const std::string& role);

  /// The same, waiting for the holder to let go instead of refusing: for the short critical
  /// sections several writers of one directory take in turn (a sweep's array tasks binding
  /// their run ids). @throws cher::Error when the file cannot be created, locked or written.
  static DirectoryLock AcquireWaiting(const std::string& lock_path, const std::string& role);

  /// The holder named in `lock_path`, if the file exists and names one. Says nothing of whether
  /// that process still holds the lock: see IsHeld().
  static std::optional<LockHolder> ReadHolder(const std::string& lock_path);

  /// Whether some process holds the lock at `lock_path` now.
  static bool IsHeld(const std::string& lock_path);

  DirectoryLock(DirectoryLock&& other) noexcept;
  DirectoryLock& operator=(DirectoryLock&& other) noexcept;
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;
  ~DirectoryLock();

  const std::string& path() const { return path_; }

 private:
  DirectoryLock(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  static DirectoryLock Take(const std::string& lock_path, const std::string& role, bool wait);
  int fd_ = -1;
  std::string path_;
};

/// "pid 123 on host h (cher-learner, since 2026-12-15T20:00:00Z)".
std::string DescribeHolder(const LockHolder& holder);

}  // namespace cher
