#pragma once
/// @file
/// The cher LCM types as data, for tools that handle any message: each type's LCM name,
/// fingerprint, stream and safe wire walkers, found by a message's fingerprint or its channel.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/transport/validation.h"

namespace cher::transport {

/// One cher LCM type.
struct WireType {
  const char* lcm_name;  ///< e.g. "lcmt_metrics"
  int64_t fingerprint;   ///< its LCM fingerprint (lcm-gen's getHash())
  const char* stream;    ///< the stream that carries it, e.g. "METRICS"
  /// transport::DescribeWire for this type.
  std::pair<std::vector<transport::WireField>, std::optional<transport::DecodeError>> (*describe)(
      std::span<const uint8_t>);
  /// transport::ValidateWire for this type.
  std::optional<transport::DecodeError> (*validate)(std::span<const uint8_t>,
                                                    const transport::Expectations&);
};

/// Every cher type.
const std::vector<WireType>& WireTypes();

/// The type whose fingerprint the first 8 bytes carry, or nullptr.
const WireType* TypeByFingerprint(std::span<const uint8_t> bytes);

/// The type a `CHER/<run>/<STREAM>` channel carries, or nullptr for other channels.
const WireType* TypeByChannel(std::string_view channel);

/// The run and stream of a `CHER/<run>/<STREAM>` channel, or nothing for other channels.
std::optional<std::pair<std::string, std::string>> SplitChannel(std::string_view channel);

/// The fingerprint carried in the first 8 bytes (0 when fewer).
int64_t FingerprintOf(std::span<const uint8_t> bytes);

}  // namespace cher::transport
