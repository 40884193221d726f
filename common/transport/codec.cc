#include "common/transport/codec.h"

#include <exception>
#include <string>

#include "common/messages/message_fields.h"
#include "common/transport/wire_format.h"
#include "common/util/check.h"

namespace cher::transport {
namespace {

namespace fd = cher::fields;

template <typename Message>
Decoded<typename Message::Plain> DecodeAs(std::span<const uint8_t> bytes,
                                          const Expectations& expect, bool check) {
  using Plain = typename Message::Plain;
  // the walk proves every length fits the buffer before the decoder trusts it
  if (auto error = ValidateWire<Plain>(bytes, expect)) return std::move(*error);
  try {
    Plain plain;
    internal::DecodeFields<Message>(bytes, &plain);
    if (check) {
      if (auto error = CheckMessage(plain, expect)) return std::move(*error);
    }
    return plain;
  } catch (const std::exception& e) {
    // unreachable after validation (an allocation could fail); no input may throw out of Decode
    return DecodeError{RejectReason::kLength, std::string(Message::kLcmName) +
                                                  " failed to decode validated bytes: " + e.what()};
  }
}

// a chunk is decoded as the version its fingerprint names
template <typename Plain>
Decoded<Plain> DecodeAny(std::span<const uint8_t> bytes, const Expectations& expect, bool check) {
  if constexpr (std::is_same_v<Plain, TransitionChunk>) {
    if (IsImageChunk(bytes)) return DecodeAs<fd::ImageTransitionChunkFields>(bytes, expect, check);
  }
  return DecodeAs<fd::FieldsOf<Plain>>(bytes, expect, check);
}

}  // namespace

template <typename Plain>
std::vector<uint8_t> Encode(const Plain& msg) {
  if constexpr (std::is_same_v<Plain, TransitionChunk>) {
    // a chunk without frames keeps version 1, so every other task's traffic is unchanged
    if (msg.image_bytes > 0) return internal::EncodeFields<fd::ImageTransitionChunkFields>(msg);
    CHER_THROW_UNLESS(msg.image_bytes == 0 && msg.image.empty() && msg.next_image.empty(),
                      "chunk holds ", msg.image.size(), " frame bytes but image_bytes is ",
                      msg.image_bytes);
  }
  return internal::EncodeFields<fd::FieldsOf<Plain>>(msg);
}

template <typename Plain>
Decoded<Plain> Decode(std::span<const uint8_t> bytes, const Expectations& expect) {
  return DecodeAny<Plain>(bytes, expect, true);
}

template <typename Plain>
Decoded<Plain> DecodeUnchecked(std::span<const uint8_t> bytes, const Expectations& expect) {
  return DecodeAny<Plain>(bytes, expect, false);
}

#define CHER_INSTANTIATE_CODEC(Plain)                                                   \
  template std::vector<uint8_t> Encode<Plain>(const Plain&);                            \
  template Decoded<Plain> Decode<Plain>(std::span<const uint8_t>, const Expectations&); \
  template Decoded<Plain> DecodeUnchecked<Plain>(std::span<const uint8_t>, const Expectations&);
CHER_INSTANTIATE_CODEC(TransitionChunk)
CHER_INSTANTIATE_CODEC(WeightsFragment)
CHER_INSTANTIATE_CODEC(EpisodeSummary)
CHER_INSTANTIATE_CODEC(Metrics)
CHER_INSTANTIATE_CODEC(Heartbeat)
CHER_INSTANTIATE_CODEC(Control)
CHER_INSTANTIATE_CODEC(IngestRecord)
CHER_INSTANTIATE_CODEC(ConfigMessage)
#undef CHER_INSTANTIATE_CODEC

}  // namespace cher::transport
