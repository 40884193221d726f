#include "common/transport/wire_types.h"

#include "common/messages/message_fields.h"

namespace cher::transport {
namespace t = cher::transport;

namespace {

template <typename Plain, typename Message = cher::fields::FieldsOf<Plain>>
WireType Make(const char* stream) {
  return WireType{Message::kLcmName.data(),
                  static_cast<int64_t>(cher::fields::LcmFingerprint<Message>()), stream,
                  &t::DescribeWire<Plain>, &t::ValidateWire<Plain>};
}

}  // namespace

const std::vector<WireType>& WireTypes() {
  static const std::vector<WireType> types = {
      Make<TransitionChunk>("TRANSITIONS"), Make<WeightsFragment>("WEIGHTS"),
      Make<EpisodeSummary>("EPISODES"), Make<Metrics>("METRICS"), Make<Heartbeat>("HEARTBEAT"),
      Make<Control>("CONTROL"), Make<IngestRecord>("INGEST"), Make<ConfigMessage>("CONFIG"),
      // the policies owed evaluations, in the weights' own type
      Make<WeightsFragment>("EVAL_WEIGHTS"),
      // the chunk version with frames, on the same stream (the walks take either version)
      Make<TransitionChunk, cher::fields::ImageTransitionChunkFields>("TRANSITIONS")};
  return types;
}

int64_t FingerprintOf(std::span<const uint8_t> bytes) {
  if (bytes.size() < 8) return 0;
  uint64_t value = 0;
  for (int i = 0; i < 8; ++i) value = (value << 8) | bytes[i];
  return static_cast<int64_t>(value);
}

const WireType* TypeByFingerprint(std::span<const uint8_t> bytes) {
  if (bytes.size() < 8) return nullptr;
  const int64_t fingerprint = FingerprintOf(bytes);
  for (const WireType& type : WireTypes()) {
    if (type.fingerprint == fingerprint) return &type;
  }
  return nullptr;
}

std::optional<std::pair<std::string, std::string>> SplitChannel(std::string_view channel) {
  constexpr std::string_view kPrefix = "CHER/";
  if (channel.substr(0, kPrefix.size()) != kPrefix) return std::nullopt;
  const std::string_view rest = channel.substr(kPrefix.size());
  const size_t slash = rest.rfind('/');
  if (slash == std::string_view::npos || slash == 0) return std::nullopt;
  return std::make_pair(std::string(rest.substr(0, slash)), std::string(rest.substr(slash + 1)));
}

const WireType* TypeByChannel(std::string_view channel) {
  const auto parts = SplitChannel(channel);
  if (!parts) return nullptr;
  for (const WireType& type : WireTypes()) {
    if (parts->second == type.stream) return &type;
  }
  return nullptr;
}

}  // namespace cher::transport
