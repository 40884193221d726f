#pragma once
/// @file
/// `cher-inspect log FILE --export CHANNEL --csv [--expand]`: one channel's messages as CSV, one
/// column per scalar field in wire order (after the log timestamp); arrays become their length,
/// or with `expand` one column per element (`obs[0]`, `obs[1]`, ...).

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>

#include "common/transport/event_log.h"

namespace cher::inspect {

/// What an export wrote and skipped.
struct ExportCounts {
  int64_t rows = 0;
  int64_t skipped = 0;  ///< messages on the channel that failed the safe wire walk
  /// Where the log could not be read further (seals checked): the rows end there.
  std::optional<transport::LogDamage> damage;
};

/// Writes the messages of `channel` in the log at `path` to `out` as CSV, up to its end or the
/// first damage (ExportCounts::damage).
/// @throws cher::Error when the log cannot be opened or the channel carries no cher type.
ExportCounts ExportChannelCsv(const std::string& path, const std::string& channel, bool expand,
                              std::ostream& out);

}  // namespace cher::inspect
