#pragma once
/// @file
/// Writing a whole file so that readers see the old one or the new one, never half of either:
/// the learner's and the coordinator's run files (transport.csv, pids.json, summary.json,
/// checkpoints, configs) all go through here.

#include <string>
#include <string_view>

#include "common/util/check.h"

namespace cher {

/// A failed read or write of a file, with the operating system's reason: callers tell a full
/// disk (ENOSPC, EDQUOT) or a read-only one (EROFS), which a retry will not cure, from the rest.
class IoError : public Error {
 public:
  IoError(const std::string& what, int error_number) : Error(what), error_number_(error_number) {}
  int error_number() const { return error_number_; }
  /// A full or read-only file system.
  bool out_of_space() const;

 private:
  int error_number_;
};

/// Throws IoError with `what` and the reason errno gives now.
[[noreturn]] void ThrowIoError(const std::string& what);

/// Writes `bytes` to `path` atomically: a temporary file in the same folder (named after `path`
/// and this process), fsync, rename.
/// @throws IoError naming the path and errno; the temporary file is removed.
void WriteFileAtomically(const std::string& path, std::string_view bytes);

}  // namespace cher
