#include "common/transport/validation.h"

#include <algorithm>

#include "common/messages/message_fields.h"
#include "common/transport/wire_format.h"

namespace cher::transport {

namespace fd = cher::fields;
using internal::Cat;
using internal::Checker;
using internal::WireReader;

std::string_view RejectReasonName(RejectReason reason) {
  switch (reason) {
    case RejectReason::kFingerprint:
      return "fingerprint";
    case RejectReason::kTruncated:
      return "truncated";
    case RejectReason::kLength:
      return "length";
    case RejectReason::kForeignRun:
      return "foreign_run";
    case RejectReason::kDimensions:
      return "dimensions";
    case RejectReason::kNonFinite:
      return "non_finite";
    case RejectReason::kRange:
      return "range";
  }
  return "unknown";
}

int64_t RejectCounts::total() const {
  int64_t sum = 0;
  for (const int64_t n : by_reason) sum += n;
  return sum;
}

std::string RejectCounts::ToString() const {
  std::string out;
  for (int i = 0; i < kNumRejectReasons; ++i) {
    if (i > 0) out += ' ';
    out += RejectReasonName(static_cast<RejectReason>(i));
    out += '=';
    out += std::to_string(by_reason[static_cast<size_t>(i)]);
  }
  return out;
}

bool IsImageChunk(std::span<const uint8_t> bytes) {
  if (bytes.size() < 8) return false;
  uint64_t hash = 0;
  for (size_t i = 0; i < 8; ++i) hash = (hash << 8) | bytes[i];
  return hash == fd::LcmFingerprint<fd::ImageTransitionChunkFields>();
}

namespace {

// Checks a message may need after its fields are walked; version 1 of the chunk refuses a
// receiver that expects frames.
template <typename Message>
bool AfterFields(WireReader&, const Message*) {
  return true;
}

bool AfterFields(WireReader& r, const fd::TransitionChunkFields*) {
  const auto& dims = r.expect().dims;
  if (!dims || dims->image_bytes <= 0) return true;
  return r.Fail(RejectReason::kDimensions,
                Cat("carries no frames (lcmt_transition_chunk), expected ", dims->image_bytes,
                    " bytes per frame"));
}

template <typename Message>
void WalkMessage(WireReader& r) {
  (void)(r.Fingerprint(fd::LcmFingerprint<Message>(), Message::kLcmName) &&
         internal::WalkFields<Message>(r) && AfterFields(r, static_cast<const Message*>(nullptr)) &&
         r.Finish());
}

// a chunk is walked as the version its fingerprint names
template <typename Plain>
void Walk(WireReader& r) {
  if constexpr (std::is_same_v<Plain, TransitionChunk>) {
    if (IsImageChunk(r.bytes())) {
      WalkMessage<fd::ImageTransitionChunkFields>(r);
      return;
    }
  }
  WalkMessage<fd::FieldsOf<Plain>>(r);
}

template <typename Plain>
constexpr std::string_view Label() {
  return fd::FieldsOf<Plain>::kLabel;
}

}  // namespace

template <typename Plain>
std::optional<DecodeError> ValidateWire(std::span<const uint8_t> bytes,
                                        const Expectations& expect) {
  WireReader reader(bytes, Label<Plain>(), expect, nullptr);
  Walk<Plain>(reader);
  return reader.TakeError();
}

template <typename Plain>
std::pair<std::vector<WireField>, std::optional<DecodeError>> DescribeWire(
    std::span<const uint8_t> bytes) {
  const Expectations anything;
  std::vector<WireField> layout;
  WireReader reader(bytes, Label<Plain>(), anything, &layout);
  Walk<Plain>(reader);
  return {std::move(layout), reader.TakeError()};
}

namespace {

// the checks that relate fields to each other, after the description's field-by-field ones
template <typename Plain>
void Relations(Checker&, const Plain&) {}

void Relations(Checker& c, const WeightsFragment& m) {
  c.Range("fragment_index", m.fragment_index, 0, std::max(m.fragment_count, 1) - 1);
  c.Range("total_bytes", m.total_bytes, 0,
          std::min<int64_t>(c.limits().max_weights_bytes,
                            int64_t{std::max(m.fragment_count, 0)} * kMaxFragmentPayload));
  if (m.total_bytes % 4 != 0) {
    c.Fail(RejectReason::kRange,
           Cat("total_bytes is ", m.total_bytes, ", expected a multiple of 4 (float32 values)"));
  }
  c.Range("payload_size", static_cast<int64_t>(m.payload.size()), 0,
          std::min<int64_t>(kMaxFragmentPayload, std::max<int64_t>(m.total_bytes, 0)));
  if (c.failed()) return;
  // the nets' parameters must fill the whole payload exactly; the sum stops before it could
  // overflow, as soon as it passes the declared total
  const int64_t want = m.total_bytes / 4;
  int64_t floats = 0;
  for (const int64_t params : m.net_params) {
    if (params > want - floats) {
      c.Fail(RejectReason::kRange, Cat("net_params add up to more than total_bytes ", m.total_bytes,
                                       " allows (", want, " floats)"));
      return;
    }
    floats += params;
  }
  if (floats != want) {
    c.Fail(RejectReason::kRange, Cat("net_params add up to ", floats, " floats (", floats * 4,
                                     " bytes), expected total_bytes ", m.total_bytes));
  }
}

void Relations(Checker& c, const Metrics& m) {
  if (m.steps_per_s < 0 || m.updates_per_s < 0) {
    c.Fail(RejectReason::kRange, Cat("rates are ", m.steps_per_s, " steps/s and ", m.updates_per_s,
                                     " updates/s, expected >= 0"));
  }
}

void Relations(Checker& c, const Heartbeat& m) {
  if (m.rss_mb < 0) c.Fail(RejectReason::kRange, Cat("rss_mb is ", m.rss_mb, ", expected >= 0"));
}

void Relations(Checker& c, const IngestRecord& m) {
  c.AtLeast("updates_after", m.updates_after, m.updates_before);
}

}  // namespace

template <typename Plain>
std::optional<DecodeError> CheckMessage(const Plain& m, const Expectations& expect) {
  // every chunk is checked as version 2, whose fields are all of a chunk's (frames of 0 bytes
  // for a chunk without)
  using Message = std::conditional_t<std::is_same_v<Plain, TransitionChunk>,
                                     fd::ImageTransitionChunkFields, fd::FieldsOf<Plain>>;
  Checker c(Message::kLabel, expect);
  internal::CheckFields<Message>(c, m, expect);
  if (!c.failed()) Relations(c, m);
  return c.Take();
}

#define CHER_INSTANTIATE_WIRE(Plain)                                                          \
  template std::optional<DecodeError> ValidateWire<Plain>(std::span<const uint8_t>,           \
                                                          const Expectations&);               \
  template std::pair<std::vector<WireField>, std::optional<DecodeError>> DescribeWire<Plain>( \
      std::span<const uint8_t>);                                                              \
  template std::optional<DecodeError> CheckMessage<Plain>(const Plain&, const Expectations&);
CHER_INSTANTIATE_WIRE(TransitionChunk)
CHER_INSTANTIATE_WIRE(WeightsFragment)
CHER_INSTANTIATE_WIRE(EpisodeSummary)
CHER_INSTANTIATE_WIRE(Metrics)
CHER_INSTANTIATE_WIRE(Heartbeat)
CHER_INSTANTIATE_WIRE(Control)
CHER_INSTANTIATE_WIRE(IngestRecord)
CHER_INSTANTIATE_WIRE(ConfigMessage)
#undef CHER_INSTANTIATE_WIRE

}  // namespace cher::transport
