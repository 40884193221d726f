#include "common/util/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace cher {

bool IoError::out_of_space() const {
  return error_number_ == ENOSPC || error_number_ == EDQUOT || error_number_ == EROFS;
}

void ThrowIoError(const std::string& what) {
  const int error = errno;
  throw IoError(what + ": " + std::strerror(error), error);
}

void WriteFileAtomically(const std::string& path, std::string_view bytes) {
  const std::string temp = path + ".tmp" + std::to_string(::getpid());
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int error = errno;
    throw IoError("cannot create " + temp + ": " + std::strerror(error), error);
  }
  auto fail = [&](const std::string& what, bool close_fd) {
    const int error = errno;
    if (close_fd) ::close(fd);
    ::unlink(temp.c_str());
    throw IoError("cannot " + what + ": " + std::strerror(error), error);
  };
  size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail("write " + temp, true);
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) fail("sync " + temp, true);
  if (::close(fd) != 0) fail("close " + temp, false);
  if (::rename(temp.c_str(), path.c_str()) != 0) fail("rename " + temp + " to " + path, false);
}

}  // namespace cher
