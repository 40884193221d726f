#pragma once
/// @file
/// An actor's receiving side of the weights broadcast, for the suites that time it (transport,
/// lan): it steps the run's environment with its policy and, between steps, applies each newly
/// completed version, as cher-actor does, recording when each arrived and which version it acted
/// on over time.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/config/run_config.h"

namespace cher::bench {

/// What one receiver saw.
struct WeightsReceipts {
  /// Each version applied: its number, its publish time (the fragments' utime) and when it was
  /// applied (µs since the epoch).
  std::vector<int64_t> versions, published_utime, applied_utime;
  /// Every 10 ms of acting: the time and the version acted on (0 before the first).
  std::vector<int64_t> held_utime, held_version;
};

/// Receives `config`'s weights on `url` until `max_versions` are applied or `seconds` pass,
/// calling `ready` once subscribed. @throws cher::Error on a fragment that fails to decode.
WeightsReceipts ReceiveWeights(const config::RunConfig& config, const std::string& url,
                               int max_versions, double seconds,
                               const std::function<void()>& ready);

/// Publish → applied of every version in `receipts`, in µs.
std::vector<int64_t> Latencies(const WeightsReceipts& receipts);

/// The `p` quantile of `values` (the nearest rank at or above it).
/// @throws cher::Error when `values` is empty (no version arrived).
double Percentile(std::vector<int64_t> values, double p);

/// `receipts` as one line of space-separated numbers, and back (for a child's pipe).
std::string ToLine(const WeightsReceipts& receipts);
WeightsReceipts FromLine(const std::string& line);

}  // namespace cher::bench
