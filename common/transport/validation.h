#pragma once
/// @file
/// Safe checking of received LCM bytes and of decoded messages. A decoder resizes arrays to
/// lengths read from the wire, so hostile or damaged bytes are walked here first: the
/// fingerprint, then every length and dimension field against the bytes that remain, the
/// receiver's expected dimensions and fixed limits. Only bytes that pass are decoded; the decoded
/// message is then checked for its run, finite numbers and sane ranges. The walk and the checks
/// follow each message's description (common/messages/message_fields.h). Every rejection carries
/// a reason (for counting) and a message that says what was expected and what came.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "common/messages/messages.h"

namespace cher::transport {

/// Why a received message was rejected; each reason has a stable name for counters.
enum class RejectReason : int {
  kFingerprint = 0,  ///< the first 8 bytes are not this type's fingerprint
  kTruncated,        ///< the bytes end before the fields they must hold
  kLength,           ///< a length or count field is negative, over its limit, or bytes trail
  kForeignRun,       ///< run_id is not the receiver's run
  kDimensions,       ///< dimensions differ from what the receiver expects
  kNonFinite,        ///< a floating-point value is NaN or infinite
  kRange,            ///< a value lies outside its documented range
};

/// Number of RejectReason values.
inline constexpr int kNumRejectReasons = 7;

/// The stable counter name of `reason`: "fingerprint", "truncated", "length", "foreign_run",
/// "dimensions", "non_finite" or "range".
std::string_view RejectReasonName(RejectReason reason);

/// A rejection: the reason and a human message naming the field, what was expected and what came.
struct DecodeError {
  RejectReason reason = RejectReason::kFingerprint;
  std::string message;
};

/// The outcome of a safe decode: either the message or the reason it was rejected.
template <typename T>
class Decoded {
 public:
  /// An accepted message.
  Decoded(T value) : state_(std::move(value)) {}  // NOLINT(runtime/explicit)
  /// A rejected message.
  Decoded(DecodeError error) : state_(std::move(error)) {}  // NOLINT(runtime/explicit)

  /// True when the message was accepted.
  bool ok() const { return state_.index() == 0; }
  /// Same as ok().
  explicit operator bool() const { return ok(); }

  /// The accepted message; @pre ok().
  const T& value() const& { return std::get<0>(state_); }
  /// The accepted message, moved out; @pre ok().
  T&& value() && { return std::get<0>(std::move(state_)); }

  /// The rejection; @pre !ok().
  const DecodeError& error() const { return std::get<1>(state_); }

 private:
  std::variant<T, DecodeError> state_;
};

/// Counts of rejected messages by reason, for the counters each receiver keeps and reports.
struct RejectCounts {
  std::array<int64_t, kNumRejectReasons> by_reason{};

  /// Counts one rejection.
  void Add(RejectReason reason) { ++by_reason[static_cast<size_t>(reason)]; }
  /// Counts the rejection held in `error`.
  void Add(const DecodeError& error) { Add(error.reason); }
  /// Rejections counted for `reason`.
  int64_t count(RejectReason reason) const { return by_reason[static_cast<size_t>(reason)]; }
  /// All rejections counted.
  int64_t total() const;
  /// "fingerprint=0 truncated=3 ..." in reason order, for logs.
  std::string ToString() const;

  bool operator==(const RejectCounts&) const = default;
};

/// Dimensions a receiver expects in transition chunks (from its resolved environment).
struct ExpectedDims {
  int32_t obs_dim = 0;
  int32_t context_dim = 0;
  int32_t goal_dim = 0;
  int32_t action_dim = 0;
  int32_t image_bytes = 0;  ///< bytes per frame; 0: the chunks carry no frames

  bool operator==(const ExpectedDims&) const = default;
};

/// Largest fragment payload in bytes; keeps every weights datagram under LCM's fragmentation size.
inline constexpr int32_t kMaxFragmentPayload = 60000;
/// Smallest fragment payload a run may ask for (learner.weights_fragment_bytes): below it the
/// fragment's own header outweighs what it carries.
inline constexpr int32_t kMinFragmentPayload = 512;

/// Hard limits on counts and sizes in received messages: far above any real run, low enough that
/// nothing received can make a receiver allocate more than a few tens of MiB.
struct Limits {
  int32_t max_chunk_steps = 16384;      ///< steps in one transition chunk
  int32_t max_dim = 4096;               ///< any one dimension (obs, context, goal, action)
  int32_t max_image_bytes = 1 << 16;    ///< bytes of one frame in a chunk (a 128 × 128 RGB one)
  int32_t max_named_values = 1024;      ///< named extras (chunk/episode info, metric values)
  int32_t max_actors = 4096;            ///< entries in a CONTROL message
  int32_t max_ingest_chunks = 1 << 20;  ///< chunks in one ingest record
  int32_t max_nets = 64;                ///< networks in one weights version
  int32_t max_fragments = 4096;         ///< fragments in one weights version
  int64_t max_weights_bytes = int64_t{64} << 20;  ///< payload of a whole weights version
  int32_t max_name_bytes = 256;                   ///< names, ids, roles, hosts, states, URLs
  int32_t max_text_bytes = 1 << 20;               ///< free text: config TOML, stop reasons
};

/// What a receiver expects of the messages it accepts.
struct Expectations {
  /// The receiver's run; messages of any other run are rejected. Empty accepts every run (for
  /// observers such as loggers and inspectors).
  std::string run_id;
  /// When set, chunks whose dimensions differ are rejected.
  std::optional<ExpectedDims> dims;
  /// Size limits applied to every message.
  Limits limits;
};

/// Checks raw bytes of the LCM type that mirrors `Plain` (one of the structs in messages.h)
/// without decoding them: the fingerprint, every length and dimension field against the
/// remaining bytes, `expect.dims`, `expect.limits` and `expect.run_id`, and that no bytes trail.
/// Returns the first problem found, or nothing when the decoder may safely run.
template <typename Plain>
std::optional<DecodeError> ValidateWire(std::span<const uint8_t> bytes, const Expectations& expect);

/// Whether `bytes` begin with the fingerprint of lcmt_image_transition_chunk, the chunk version
/// that carries frames (ValidateWire and Decode of TransitionChunk take both versions).
bool IsImageChunk(std::span<const uint8_t> bytes);

/// Checks a decoded (or locally built) message of one of the structs in messages.h: its run,
/// its dimensions against `expect.dims` (a chunk's), every array's size against its counts, then
/// each field's range, finiteness and allowed values as its description says, then the relations
/// between fields (a fragment's index below its count and its nets adding up to its total, an
/// ingest record's updates not going back, rates and memory not negative). A heartbeat's
/// dimensions are not compared with `expect.dims`: a receiver compares them itself, to name a
/// mismatched process rather than drop its heartbeat.
template <typename Plain>
std::optional<DecodeError> CheckMessage(const Plain& msg, const Expectations& expect);

/// What one field of an encoding is, for WireField.
enum class WireKind {
  kFingerprint,   ///< the 8-byte type fingerprint
  kInt8,          ///< int8 scalar or array elements
  kInt32,         ///< int32 scalar or array elements (not a length)
  kInt64,         ///< int64 scalar or array elements
  kFloat32,       ///< float scalar or array elements
  kFloat64,       ///< double scalar or array elements
  kByte,          ///< byte array elements
  kCount,         ///< int32 that sizes later arrays (num_steps, num_info, payload_size, ...)
  kDimension,     ///< int32 chunk dimension that sizes later arrays (obs_dim, ...)
  kStringLength,  ///< int32 string length, including the terminating NUL
  kStringBytes,   ///< a string's characters and its terminating NUL
};

/// One field (or one whole array) of an encoding, located by walking the wire format.
struct WireField {
  std::string name;  ///< field name, e.g. "obs" or "info_names[2]"
  WireKind kind = WireKind::kInt8;
  size_t offset = 0;        ///< first byte of the field
  size_t size = 0;          ///< bytes of the field (all elements of an array)
  size_t element_size = 0;  ///< bytes of one element (the field size for scalars)
};

/// Walks an encoding of the LCM type that mirrors `Plain` and lists its fields in wire order,
/// stopping at the first problem (which is returned too). For tests that mutate valid encodings
/// field by field, and for inspection tools. Applies no run or dimension expectations.
template <typename Plain>
std::pair<std::vector<WireField>, std::optional<DecodeError>> DescribeWire(
    std::span<const uint8_t> bytes);

}  // namespace cher::transport
