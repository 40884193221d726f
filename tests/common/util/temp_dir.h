#pragma once
// A fresh directory under /tmp for one test, removed when it ends.

#include <stdlib.h>

#include <filesystem>
#include <string>

namespace cher::testing {

class TempDir {
 public:
  TempDir() {
    char pattern[] = "/tmp/cher-test-XXXXXX";
    path_ = ::mkdtemp(pattern);
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::string str() const { return path_.string(); }

 private:
  std::filesystem::path path_;
};

}  // namespace cher::testing
