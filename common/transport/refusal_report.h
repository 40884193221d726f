#pragma once
/// @file
/// A transport's refused sends as log lines at a bounded rate: under a firewall that refuses one
/// datagram in twenty, a line per refusal would be a line per few milliseconds.

#include <chrono>
#include <optional>
#include <string>

#include "common/transport/transport.h"

namespace cher::transport {

/// Says what was refused since its last line, at most once per period.
class RefusalReport {
 public:
  using Clock = std::chrono::steady_clock;

  /// @throws cher::Error unless `period_s` is positive and finite.
  explicit RefusalReport(double period_s = 10.0);

  /// A line to log at `now` ("LCM refused 12 sends in the last 10 s: WEIGHTS 10, EPISODES 2
  /// (last: errno 1, Operation not permitted); each is lost like a dropped datagram"), or none
  /// when nothing more was refused or the last line is less than a period old.
  std::optional<std::string> Poll(const PublishRefusals& refusals, Clock::time_point now);

  /// The totals for a process's last words, or none when nothing was refused.
  static std::optional<std::string> Totals(const PublishRefusals& refusals);

 private:
  double period_s_;
  PublishRefusals reported_;  // the counts the last line covered
  std::optional<Clock::time_point> last_line_;
};

}  // namespace cher::transport
