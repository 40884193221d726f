#include "coordinator/port_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "common/util/check.h"

namespace cher::coordinator {
namespace {

// position of the port digits in a udpm URL: after the last ':' of the host part
std::pair<size_t, size_t> PortSpan(const std::string& url) {
  CHER_THROW_UNLESS(url.rfind("udpm://", 0) == 0, "expected a udpm://ADDR:PORT URL, got '", url,
                    "'");
  const size_t end = std::min(url.find('?'), url.size());
  const size_t colon = url.rfind(':', end - 1);
  CHER_THROW_UNLESS(colon != std::string::npos && colon > 6, "LCM URL '", url, "' has no port");
  return {colon + 1, end};
}

}  // namespace

std::optional<PortLock> PortLock::Acquire(int first_port, int count, const std::string& dir) {
  CHER_THROW_UNLESS(first_port > 0 && count > 0 && first_port + count - 1 <= 65535, "port range [",
                    first_port, ", ", first_port + count, ") is not valid");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  CHER_THROW_UNLESS(!ec, "cannot create the port lock directory '", dir, "': ", ec.message());
  // everyone on the host must be able to lock here, whoever made the directory
  ::chmod(dir.c_str(), 01777);
  for (int port = first_port; port < first_port + count; ++port) {
    const std::string path = dir + "/" + std::to_string(port) + ".lock";
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    CHER_THROW_UNLESS(fd >= 0, "cannot open port lock '", path, "': ", std::strerror(errno));
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) {
      // the holder's pid, for people reading the directory (the lock itself is what counts)
      const std::string pid = std::to_string(::getpid()) + "\n";
      if (::ftruncate(fd, 0) == 0) {
        [[maybe_unused]] const ssize_t written = ::pwrite(fd, pid.data(), pid.size(), 0);
      }
      return PortLock(fd, port, path);
    }
    ::close(fd);
  }
  return std::nullopt;
}

PortLock::PortLock(PortLock&& other) noexcept
    : fd_(other.fd_), port_(other.port_), path_(std::move(other.path_)) {
  other.fd_ = -1;
}

PortLock& PortLock::operator=(PortLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.fd_;
    port_ = other.port_;
    path_ = std::move(other.path_);
    other.fd_ = -1;
  }
  return *this;
}

PortLock::~PortLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the last descriptor releases the flock
}

int UrlPort(const std::string& url) {
  const auto [begin, end] = PortSpan(url);
  const std::string digits = url.substr(begin, end - begin);
  CHER_THROW_UNLESS(!digits.empty() && digits.find_first_not_of("0123456789") == std::string::npos,
                    "LCM URL '", url, "' has port '", digits, "', expected a number");
  const int port = std::stoi(digits);
  CHER_THROW_UNLESS(port > 0 && port <= 65535, "LCM URL '", url, "' has port ", port,
                    ", expected 1..65535");
  return port;
}

std::string UrlWithPort(const std::string& url, int port) {
  UrlPort(url);  // validates
  const auto [begin, end] = PortSpan(url);
  return url.substr(0, begin) + std::to_string(port) + url.substr(end);
}

}  // namespace cher::coordinator
