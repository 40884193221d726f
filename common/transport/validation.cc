#include "common/transport/validation.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "cher/lcmt_config.hpp"
#include "cher/lcmt_control.hpp"
#include "cher/lcmt_episode_summary.hpp"
#include "cher/lcmt_heartbeat.hpp"
#include "cher/lcmt_image_transition_chunk.hpp"
#include "cher/lcmt_ingest_record.hpp"
#include "cher/lcmt_metrics.hpp"
#include "cher/lcmt_transition_chunk.hpp"
#include "cher/lcmt_weights_fragment.hpp"

namespace cher::transport {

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
  return hash == static_cast<uint64_t>(cher::lcmt_image_transition_chunk::getHash());
}

namespace {

/// Quotes received text for an error message: printable ASCII kept, the rest escaped, cut at 48.
std::string Quote(std::string_view text) {
  std::string out = "'";
  size_t shown = 0;
  for (const char c : text) {
    if (++shown > 48) {
      out += "...";
      break;
    }
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f && c != '\\' && c != '\'') {
      out += c;
    } else {
      char esc[8];
      std::snprintf(esc, sizeof(esc), "\\x%02x", u);
      out += esc;
    }
  }
  return out + "'";
}

std::string Hex(uint64_t value) {
  char text[24];
  std::snprintf(text, sizeof(text), "0x%016llx", static_cast<unsigned long long>(value));
  return text;
}

template <typename... Parts>
std::string Cat(Parts&&... parts) {
  std::ostringstream out;
  (out << ... << std::forward<Parts>(parts));
  return out.str();
}

/// Names of all cher LCM types with their fingerprints, to name a message sent on the wrong
/// channel.
struct KnownType {
  const char* name;
  uint64_t hash;
};
const std::array<KnownType, 9>& KnownTypes() {
  static const std::array<KnownType, 9> types = {{
      {"lcmt_transition_chunk", static_cast<uint64_t>(cher::lcmt_transition_chunk::getHash())},
      {"lcmt_image_transition_chunk",
       static_cast<uint64_t>(cher::lcmt_image_transition_chunk::getHash())},
      {"lcmt_weights_fragment", static_cast<uint64_t>(cher::lcmt_weights_fragment::getHash())},
      {"lcmt_episode_summary", static_cast<uint64_t>(cher::lcmt_episode_summary::getHash())},
      {"lcmt_metrics", static_cast<uint64_t>(cher::lcmt_metrics::getHash())},
      {"lcmt_heartbeat", static_cast<uint64_t>(cher::lcmt_heartbeat::getHash())},
      {"lcmt_control", static_cast<uint64_t>(cher::lcmt_control::getHash())},
      {"lcmt_ingest_record", static_cast<uint64_t>(cher::lcmt_ingest_record::getHash())},
      {"lcmt_config", static_cast<uint64_t>(cher::lcmt_config::getHash())},
  }};
  return types;
}

size_t ElementSize(WireKind kind) {
  switch (kind) {
    case WireKind::kFingerprint:
    case WireKind::kInt64:
    case WireKind::kFloat64:
      return 8;
    case WireKind::kInt32:
    case WireKind::kFloat32:
    case WireKind::kCount:
    case WireKind::kDimension:
    case WireKind::kStringLength:
      return 4;
    case WireKind::kInt8:
    case WireKind::kByte:
    case WireKind::kStringBytes:
      return 1;
  }
  return 1;
}

/// Walks an LCM encoding field by field, bounds-checking every read. After the first failure
/// every call returns false, so walks read as one chain of `&&`.
class WireReader {
 public:
  WireReader(std::span<const uint8_t> bytes, std::string_view type, const Expectations& expect,
             std::vector<WireField>* layout)
      : bytes_(bytes), type_(type), expect_(expect), layout_(layout) {}

  const Limits& limits() const { return expect_.limits; }
  const Expectations& expect() const { return expect_; }
  std::span<const uint8_t> bytes() const { return bytes_; }

  bool Fail(RejectReason reason, std::string message) {
    if (!error_) error_ = DecodeError{reason, Cat(type_, " ", message)};
    return false;
  }

  std::optional<DecodeError> TakeError() { return std::move(error_); }

  bool Fingerprint(int64_t expected_signed, std::string_view lcm_name) {
    if (bytes_.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
      return Fail(RejectReason::kLength, Cat("message is ", bytes_.size(), " bytes, over 2 GiB"));
    }
    uint64_t hash = 0;
    if (!Read("fingerprint", WireKind::kFingerprint, &hash)) return false;
    const auto expected = static_cast<uint64_t>(expected_signed);
    if (hash == expected) return true;
    for (const KnownType& known : KnownTypes()) {
      if (known.hash == hash) {
        return Fail(RejectReason::kFingerprint,
                    Cat("fingerprint ", Hex(hash), " is ", known.name, "'s, expected ", lcm_name,
                        " (", Hex(expected), ")"));
      }
    }
    return Fail(RejectReason::kFingerprint,
                Cat("fingerprint is ", Hex(hash), ", expected ", lcm_name, " (", Hex(expected),
                    "): not a cher message, or built from other .lcm definitions"));
  }

  bool Int(const char* name, WireKind kind) {
    uint64_t unused = 0;
    return Read(name, kind, &unused);
  }

  bool Real(const char* name, WireKind kind) { return Int(name, kind); }

  /// Reads an int32 that sizes later arrays; it must lie in [0, max].
  bool Count(const char* name, int64_t max, int64_t* out, WireKind kind = WireKind::kCount) {
    uint64_t raw = 0;
    if (!Read(name, kind, &raw)) return false;
    const auto value = static_cast<int32_t>(static_cast<uint32_t>(raw));
    if (value < 0 || value > max) {
      return Fail(RejectReason::kLength, Cat(name, " is ", value, ", expected 0..", max));
    }
    *out = value;
    return true;
  }

  /// Reads a chunk dimension; it must lie in [0, max_dim] and equal the expected one when given.
  bool Dimension(const char* name, std::optional<int32_t> expected, int64_t* out) {
    if (!Count(name, limits().max_dim, out, WireKind::kDimension)) return false;
    if (expected && *out != *expected) {
      return Fail(RejectReason::kDimensions, Cat(name, " is ", *out, ", expected ", *expected));
    }
    return true;
  }

  /// Reads a string: int32 length including the NUL, the characters, the NUL.
  bool String(const std::string& name, int64_t max_chars, std::string_view* out = nullptr) {
    uint64_t raw = 0;
    if (!Read((name + " length").c_str(), WireKind::kStringLength, &raw)) return false;
    const auto length = static_cast<int32_t>(static_cast<uint32_t>(raw));
    if (length < 1 || length - 1 > max_chars) {
      return Fail(RejectReason::kLength, Cat(name, " length is ", length, ", expected 1..",
                                             max_chars + 1, " (characters plus NUL)"));
    }
    const size_t start = pos_;
    if (!Need(name, static_cast<uint64_t>(length))) return false;
    const auto* chars = reinterpret_cast<const char*>(bytes_.data() + start);
    const std::string_view text(chars, static_cast<size_t>(length - 1));
    if (chars[length - 1] != '\0') {
      return Fail(RejectReason::kLength, Cat(name, " (", length, " bytes) is not NUL-terminated"));
    }
    if (const size_t nul = text.find('\0'); nul != std::string_view::npos) {
      return Fail(RejectReason::kLength,
                  Cat(name, " holds a NUL at character ", nul, " of ", length - 1));
    }
    Record(name, WireKind::kStringBytes, start, static_cast<size_t>(length), 1);
    pos_ += static_cast<size_t>(length);
    if (out != nullptr) *out = text;
    return true;
  }

  /// Reads the run_id string and rejects a run other than the expected one.
  bool RunId() {
    std::string_view run;
    if (!String("run_id", limits().max_name_bytes, &run)) return false;
    if (!expect_.run_id.empty() && run != expect_.run_id) {
      return Fail(RejectReason::kForeignRun,
                  Cat("run_id is ", Quote(run), ", expected ", Quote(expect_.run_id)));
    }
    return true;
  }

  /// Skips an array of `count` elements of `kind`; @pre 0 <= count, bounded by a limit.
  bool Array(const char* name, WireKind kind, int64_t count) {
    const size_t element = ElementSize(kind);
    const uint64_t size = static_cast<uint64_t>(count) * element;
    const size_t start = pos_;
    if (!Need(name, size)) return false;
    if (size > 0) Record(name, kind, start, static_cast<size_t>(size), element);
    pos_ += static_cast<size_t>(size);
    return true;
  }

  /// Reads `count` strings of at most `max_chars` characters each.
  bool Strings(const char* name, int64_t count, int64_t max_chars) {
    for (int64_t i = 0; i < count; ++i) {
      if (!String(Cat(name, "[", i, "]"), max_chars)) return false;
    }
    return true;
  }

  /// Demands that the walk consumed every received byte.
  bool Finish() {
    if (pos_ != bytes_.size()) {
      return Fail(RejectReason::kLength, Cat("encoding ends at byte ", pos_, " but ", bytes_.size(),
                                             " bytes came (", bytes_.size() - pos_, " trailing)"));
    }
    return true;
  }

 private:
  bool Need(std::string_view name, uint64_t size) {
    if (error_) return false;
    const size_t remaining = bytes_.size() - pos_;
    if (size > remaining) {
      return Fail(RejectReason::kTruncated,
                  Cat(name, " needs ", size, " bytes at byte ", pos_, " but only ", remaining,
                      " remain of ", bytes_.size(), ": message truncated"));
    }
    return true;
  }

  /// Reads one big-endian scalar of `kind` into the low bits of `out`.
  bool Read(const char* name, WireKind kind, uint64_t* out) {
    const size_t size = ElementSize(kind);
    if (!Need(name, size)) return false;
    uint64_t value = 0;
    for (size_t i = 0; i < size; ++i) value = (value << 8) | bytes_[pos_ + i];
    Record(name, kind, pos_, size, size);
    pos_ += size;
    *out = value;
    return true;
  }

  void Record(std::string_view name, WireKind kind, size_t offset, size_t size, size_t element) {
    if (layout_ != nullptr) layout_->push_back({std::string(name), kind, offset, size, element});
  }

  std::span<const uint8_t> bytes_;
  std::string_view type_;
  const Expectations& expect_;
  std::vector<WireField>* layout_;
  size_t pos_ = 0;
  std::optional<DecodeError> error_;
};

constexpr WireKind kI8 = WireKind::kInt8;
constexpr WireKind kI32 = WireKind::kInt32;
constexpr WireKind kI64 = WireKind::kInt64;
constexpr WireKind kF32 = WireKind::kFloat32;
constexpr WireKind kF64 = WireKind::kFloat64;

// one walk per type, in the field order of its .lcm file

// the fields of lcmt_transition_chunk after its fingerprint; `steps` receives num_steps
bool WalkChunkFields(WireReader& r, int64_t* steps) {
  const Limits& lim = r.limits();
  const auto& dims = r.expect().dims;
  auto want = [&dims](int32_t ExpectedDims::*field) -> std::optional<int32_t> {
    if (!dims) return std::nullopt;
    return (*dims).*field;
  };
  int64_t obs = 0, ctx = 0, goal = 0, act = 0, info = 0;
  return r.Int("utime", kI64) && r.RunId() && r.Int("actor_id", kI32) &&
         r.Int("actor_incarnation", kI64) && r.Int("seq", kI64) &&
         r.String("env_name", lim.max_name_bytes) && r.Int("config_hash", kI64) &&
         r.Int("learner_incarnation", kI64) && r.Int("weights_version", kI64) &&
         r.Int("actor_steps", kI64) && r.Dimension("obs_dim", want(&ExpectedDims::obs_dim), &obs) &&
         r.Dimension("context_dim", want(&ExpectedDims::context_dim), &ctx) &&
         r.Dimension("goal_dim", want(&ExpectedDims::goal_dim), &goal) &&
         r.Dimension("action_dim", want(&ExpectedDims::action_dim), &act) &&
         r.Count("num_steps", lim.max_chunk_steps, steps) && r.Array("obs", kF32, *steps * obs) &&
         r.Array("next_obs", kF32, *steps * obs) && r.Array("context", kF32, *steps * ctx) &&
         r.Array("next_context", kF32, *steps * ctx) && r.Array("goal", kF32, *steps * goal) &&
         r.Array("action", kF32, *steps * act) && r.Array("reward", kF32, *steps) &&
         r.Array("episode_step", kI32, *steps) && r.Array("episode_index", kI64, *steps) &&
         r.Array("period_start", kI8, *steps) && r.Array("subgoal_tested", kI8, *steps) &&
         r.Array("done", kI8, *steps) && r.Array("truncated", kI8, *steps) &&
         r.Count("num_info", lim.max_named_values, &info) &&
         r.Strings("info_names", info, lim.max_name_bytes) && r.Array("info", kF32, *steps * info);
}

void Walk(WireReader& r, const TransitionChunk*) {
  int64_t steps = 0;
  const auto& dims = r.expect().dims;
  const int32_t want_image = dims ? dims->image_bytes : -1;  // -1: any
  if (!IsImageChunk(r.bytes())) {
    (void)(r.Fingerprint(cher::lcmt_transition_chunk::getHash(), "lcmt_transition_chunk") &&
           WalkChunkFields(r, &steps) &&
           (want_image <= 0 || r.Fail(RejectReason::kDimensions,
                                      Cat("carries no frames (lcmt_transition_chunk), expected ",
                                          want_image, " bytes per frame"))) &&
           r.Finish());
    return;
  }
  // version 2: the version-1 fields nested (no fingerprint of their own), then the frames
  int64_t image_steps = 0, image = 0;
  (void)(r.Fingerprint(cher::lcmt_image_transition_chunk::getHash(),
                       "lcmt_image_transition_chunk") &&
         WalkChunkFields(r, &steps) &&
         r.Count("num_steps", r.limits().max_chunk_steps, &image_steps) &&
         (image_steps == steps ||
          r.Fail(RejectReason::kDimensions,
                 Cat("num_steps is ", image_steps, ", expected the nested chunk's ", steps))) &&
         r.Count("image_bytes", r.limits().max_image_bytes, &image, WireKind::kDimension) &&
         (want_image < 0 || image == want_image ||
          r.Fail(RejectReason::kDimensions,
                 Cat("image_bytes is ", image, ", expected ", want_image))) &&
         r.Array("image", WireKind::kByte, steps * image) &&
         r.Array("next_image", WireKind::kByte, steps * image) && r.Finish());
}

void Walk(WireReader& r, const WeightsFragment*) {
  const Limits& lim = r.limits();
  int64_t nets = 0, payload = 0;
  (void)(r.Fingerprint(cher::lcmt_weights_fragment::getHash(), "lcmt_weights_fragment") &&
         r.Int("utime", kI64) && r.RunId() && r.Int("learner_incarnation", kI64) &&
         r.Int("version", kI64) && r.Int("learner_steps", kI64) && r.Int("config_hash", kI64) &&
         r.Int("fragment_index", kI32) && r.Int("fragment_count", kI32) &&
         r.Int("total_bytes", kI64) && r.Int("payload_checksum", kI64) &&
         r.Count("num_nets", lim.max_nets, &nets) &&
         r.Strings("net_names", nets, lim.max_name_bytes) && r.Array("net_params", kI64, nets) &&
         r.Count("payload_size", kMaxFragmentPayload, &payload) &&
         r.Array("payload", WireKind::kByte, payload) && r.Finish());
}

void Walk(WireReader& r, const EpisodeSummary*) {
  const Limits& lim = r.limits();
  int64_t info = 0;
  (void)(r.Fingerprint(cher::lcmt_episode_summary::getHash(), "lcmt_episode_summary") &&
         r.Int("utime", kI64) && r.RunId() && r.Int("actor_id", kI32) &&
         r.Int("actor_incarnation", kI64) && r.Int("is_eval", kI8) &&
         r.Int("episode_index", kI64) && r.Int("learner_incarnation", kI64) &&
         r.Int("weights_version", kI64) && r.Int("learner_steps", kI64) &&
         r.Int("actor_steps", kI64) && r.Int("length", kI32) && r.Real("episode_return", kF64) &&
         r.Int("success", kI8) && r.Int("truncated", kI8) && r.Int("target_index", kI32) &&
         r.Count("num_info", lim.max_named_values, &info) &&
         r.Strings("info_names", info, lim.max_name_bytes) && r.Array("info", kF64, info) &&
         r.Finish());
}

void Walk(WireReader& r, const Metrics*) {
  const Limits& lim = r.limits();
  int64_t values = 0;
  (void)(r.Fingerprint(cher::lcmt_metrics::getHash(), "lcmt_metrics") && r.Int("utime", kI64) &&
         r.RunId() && r.Int("learner_incarnation", kI64) && r.Int("steps", kI64) &&
         r.Int("episodes", kI64) && r.Int("updates_worker", kI64) &&
         r.Int("updates_manager", kI64) && r.Int("weights_version", kI64) &&
         r.Real("steps_per_s", kF64) && r.Real("updates_per_s", kF64) &&
         r.Int("replay_size", kI64) && r.Real("lambda", kF64) && r.Real("q_worker", kF64) &&
         r.Count("num_values", lim.max_named_values, &values) &&
         r.Strings("names", values, lim.max_name_bytes) && r.Array("values", kF64, values) &&
         r.Finish());
}

void Walk(WireReader& r, const Heartbeat*) {
  const Limits& lim = r.limits();
  (void)(r.Fingerprint(cher::lcmt_heartbeat::getHash(), "lcmt_heartbeat") && r.Int("utime", kI64) &&
         r.RunId() && r.String("role", lim.max_name_bytes) && r.Int("actor_id", kI32) &&
         r.Int("incarnation", kI64) && r.Int("pid", kI32) &&
         r.String("hostname", lim.max_name_bytes) && r.String("state", lim.max_name_bytes) &&
         r.String("env_name", lim.max_name_bytes) && r.Int("config_hash", kI64) &&
         r.Int("obs_dim", kI32) && r.Int("context_dim", kI32) && r.Int("goal_dim", kI32) &&
         r.Int("action_dim", kI32) && r.Int("steps", kI64) && r.Int("weights_version", kI64) &&
         r.Real("rss_mb", kF64) && r.Finish());
}

void Walk(WireReader& r, const Control*) {
  const Limits& lim = r.limits();
  int64_t actors = 0;
  (void)(r.Fingerprint(cher::lcmt_control::getHash(), "lcmt_control") && r.Int("utime", kI64) &&
         r.RunId() && r.Int("learner_incarnation", kI64) && r.Int("command", kI8) &&
         r.String("reason", lim.max_text_bytes) && r.Int("learner_steps", kI64) &&
         r.Int("step_limit", kI64) && r.Count("num_actors", lim.max_actors, &actors) &&
         r.Array("actor_ids", kI32, actors) && r.Array("actor_incarnations", kI64, actors) &&
         r.Array("actor_ingested_steps", kI64, actors) && r.Array("credit_steps", kI64, actors) &&
         r.Finish());
}

void Walk(WireReader& r, const IngestRecord*) {
  const Limits& lim = r.limits();
  int64_t chunks = 0;
  (void)(r.Fingerprint(cher::lcmt_ingest_record::getHash(), "lcmt_ingest_record") &&
         r.Int("utime", kI64) && r.RunId() && r.Int("learner_incarnation", kI64) &&
         r.Int("record_index", kI64) && r.Int("learner_steps", kI64) &&
         r.Int("updates_before", kI64) && r.Int("updates_after", kI64) &&
         r.Count("num_chunks", lim.max_ingest_chunks, &chunks) &&
         r.Array("actor_ids", kI32, chunks) && r.Array("actor_incarnations", kI64, chunks) &&
         r.Array("seqs", kI64, chunks) && r.Finish());
}

void Walk(WireReader& r, const ConfigMessage*) {
  const Limits& lim = r.limits();
  (void)(r.Fingerprint(cher::lcmt_config::getHash(), "lcmt_config") && r.Int("utime", kI64) &&
         r.RunId() && r.Int("learner_incarnation", kI64) && r.Int("config_hash", kI64) &&
         r.String("lcm_url", lim.max_name_bytes) && r.String("config_toml", lim.max_text_bytes) &&
         r.Finish());
}

template <typename Plain>
constexpr std::string_view Label();
template <>
constexpr std::string_view Label<TransitionChunk>() {
  return "chunk";
}
template <>
constexpr std::string_view Label<WeightsFragment>() {
  return "weights fragment";
}
template <>
constexpr std::string_view Label<EpisodeSummary>() {
  return "episode summary";
}
template <>
constexpr std::string_view Label<Metrics>() {
  return "metrics";
}
template <>
constexpr std::string_view Label<Heartbeat>() {
  return "heartbeat";
}
template <>
constexpr std::string_view Label<Control>() {
  return "control";
}
template <>
constexpr std::string_view Label<IngestRecord>() {
  return "ingest record";
}
template <>
constexpr std::string_view Label<ConfigMessage>() {
  return "config";
}

/// Post-decode checks; the first failure is kept.
class Checker {
 public:
  Checker(std::string_view type, const Expectations& expect) : type_(type), expect_(expect) {}

  const Limits& limits() const { return expect_.limits; }

  void Fail(RejectReason reason, std::string message) {
    if (!error_) error_ = DecodeError{reason, Cat(type_, " ", message)};
  }

  void Run(const std::string& run_id) {
    if (!expect_.run_id.empty() && run_id != expect_.run_id) {
      Fail(RejectReason::kForeignRun,
           Cat("run_id is ", Quote(run_id), ", expected ", Quote(expect_.run_id)));
    }
  }

  void Range(const char* field, int64_t value, int64_t lo, int64_t hi) {
    if (value < lo || value > hi) {
      Fail(RejectReason::kRange, Cat(field, " is ", value, ", expected ", lo, "..", hi));
    }
  }

  void AtLeast(const char* field, int64_t value, int64_t lo) {
    if (value < lo) Fail(RejectReason::kRange, Cat(field, " is ", value, ", expected >= ", lo));
  }

  template <typename T>
  void AllAtLeast(const char* field, const std::vector<T>& values, int64_t lo) {
    for (size_t i = 0; i < values.size() && !error_; ++i) {
      if (static_cast<int64_t>(values[i]) < lo) {
        Fail(RejectReason::kRange,
             Cat(field, "[", i, "] is ", static_cast<int64_t>(values[i]), ", expected >= ", lo));
      }
    }
  }

  void Flags(const char* field, const std::vector<int8_t>& values) {
    for (size_t i = 0; i < values.size() && !error_; ++i) {
      if (values[i] != 0 && values[i] != 1) {
        Fail(RejectReason::kRange,
             Cat(field, "[", i, "] is ", static_cast<int>(values[i]), ", expected 0 or 1"));
      }
    }
  }

  void Finite(const char* field, double value) {
    if (!std::isfinite(value)) {
      Fail(RejectReason::kNonFinite, Cat(field, " is ", value, ", expected a finite value"));
    }
  }

  template <typename T>
  void AllFinite(const char* field, const std::vector<T>& values) {
    for (size_t i = 0; i < values.size() && !error_; ++i) {
      if (!std::isfinite(values[i])) {
        Fail(RejectReason::kNonFinite,
             Cat(field, "[", i, "] is ", values[i], ", expected a finite value"));
      }
    }
  }

  void Size(const char* field, size_t size, int64_t expected, const char* why) {
    if (size != static_cast<size_t>(expected)) {
      Fail(RejectReason::kDimensions,
           Cat(field, " holds ", size, " values, expected ", expected, " (", why, ")"));
    }
  }

  void OneOf(const char* field, const std::string& value,
             std::initializer_list<std::string_view> allowed) {
    for (const std::string_view a : allowed) {
      if (value == a) return;
    }
    std::string list;
    for (const std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
    Fail(RejectReason::kRange, Cat(field, " is ", Quote(value), ", expected one of ", list));
  }

  std::optional<DecodeError> Take() { return std::move(error_); }

 private:
  std::string_view type_;
  const Expectations& expect_;
  std::optional<DecodeError> error_;
};

}  // namespace

template <typename Plain>
std::optional<DecodeError> ValidateWire(std::span<const uint8_t> bytes,
                                        const Expectations& expect) {
  WireReader reader(bytes, Label<Plain>(), expect, nullptr);
  Walk(reader, static_cast<const Plain*>(nullptr));
  return reader.TakeError();
}

template <typename Plain>
std::pair<std::vector<WireField>, std::optional<DecodeError>> DescribeWire(
    std::span<const uint8_t> bytes) {
  const Expectations anything;
  std::vector<WireField> layout;
  WireReader reader(bytes, Label<Plain>(), anything, &layout);
  Walk(reader, static_cast<const Plain*>(nullptr));
  return {std::move(layout), reader.TakeError()};
}

#define CHER_INSTANTIATE_WIRE(Plain)                                                          \
  template std::optional<DecodeError> ValidateWire<Plain>(std::span<const uint8_t>,           \
                                                          const Expectations&);               \
  template std::pair<std::vector<WireField>, std::optional<DecodeError>> DescribeWire<Plain>( \
      std::span<const uint8_t>);
CHER_INSTANTIATE_WIRE(TransitionChunk)
CHER_INSTANTIATE_WIRE(WeightsFragment)
CHER_INSTANTIATE_WIRE(EpisodeSummary)
CHER_INSTANTIATE_WIRE(Metrics)
CHER_INSTANTIATE_WIRE(Heartbeat)
CHER_INSTANTIATE_WIRE(Control)
CHER_INSTANTIATE_WIRE(IngestRecord)
CHER_INSTANTIATE_WIRE(ConfigMessage)
#undef CHER_INSTANTIATE_WIRE

std::optional<DecodeError> CheckMessage(const TransitionChunk& m, const Expectations& expect) {
  Checker c(Label<TransitionChunk>(), expect);
  const Limits& lim = c.limits();
  c.Run(m.run_id);
  // dimensions first: the array checks below rely on them
  const std::pair<const char*, int32_t> dims[] = {{"obs_dim", m.obs_dim},
                                                  {"context_dim", m.context_dim},
                                                  {"goal_dim", m.goal_dim},
                                                  {"action_dim", m.action_dim}};
  for (const auto& [name, value] : dims) {
    if (value < 0 || value > lim.max_dim) {
      c.Fail(RejectReason::kDimensions, Cat(name, " is ", value, ", expected 0..", lim.max_dim));
    }
  }
  if (expect.dims) {
    const ExpectedDims& want = *expect.dims;
    const int32_t wanted[] = {want.obs_dim, want.context_dim, want.goal_dim, want.action_dim};
    for (size_t i = 0; i < 4; ++i) {
      if (dims[i].second != wanted[i]) {
        c.Fail(RejectReason::kDimensions,
               Cat(dims[i].first, " is ", dims[i].second, ", expected ", wanted[i]));
      }
    }
  }
  c.Range("num_steps", m.num_steps, 1, lim.max_chunk_steps);
  if (auto error = c.Take()) return error;

  const int64_t n = m.num_steps;
  const auto k = static_cast<int64_t>(m.info_names.size());
  c.Size("obs", m.obs.size(), n * m.obs_dim, "num_steps x obs_dim");
  c.Size("next_obs", m.next_obs.size(), n * m.obs_dim, "num_steps x obs_dim");
  c.Size("context", m.context.size(), n * m.context_dim, "num_steps x context_dim");
  c.Size("next_context", m.next_context.size(), n * m.context_dim, "num_steps x context_dim");
  c.Size("goal", m.goal.size(), n * m.goal_dim, "num_steps x goal_dim");
  c.Size("action", m.action.size(), n * m.action_dim, "num_steps x action_dim");
  c.Size("reward", m.reward.size(), n, "num_steps");
  c.Size("episode_step", m.episode_step.size(), n, "num_steps");
  c.Size("episode_index", m.episode_index.size(), n, "num_steps");
  c.Size("period_start", m.period_start.size(), n, "num_steps");
  c.Size("subgoal_tested", m.subgoal_tested.size(), n, "num_steps");
  c.Size("done", m.done.size(), n, "num_steps");
  c.Size("truncated", m.truncated.size(), n, "num_steps");
  c.Size("info", m.info.size(), n * k, "num_steps x num_info");
  c.Range("num_info", k, 0, lim.max_named_values);
  c.Range("image_bytes", m.image_bytes, 0, lim.max_image_bytes);
  if (expect.dims && m.image_bytes != expect.dims->image_bytes) {
    c.Fail(RejectReason::kDimensions,
           Cat("image_bytes is ", m.image_bytes, ", expected ", expect.dims->image_bytes));
  }
  c.Size("image", m.image.size(), n * m.image_bytes, "num_steps x image_bytes");
  c.Size("next_image", m.next_image.size(), n * m.image_bytes, "num_steps x image_bytes");
  if (auto error = c.Take()) return error;

  c.AllFinite("obs", m.obs);
  c.AllFinite("next_obs", m.next_obs);
  c.AllFinite("context", m.context);
  c.AllFinite("next_context", m.next_context);
  c.AllFinite("goal", m.goal);
  c.AllFinite("action", m.action);
  c.AllFinite("reward", m.reward);
  c.AllFinite("info", m.info);
  c.Range("actor_id", m.actor_id, 0, lim.max_actors - 1);
  c.AtLeast("seq", m.seq, 0);
  c.AtLeast("weights_version", m.weights_version, -1);
  c.AtLeast("actor_steps", m.actor_steps, 0);
  c.AllAtLeast("episode_step", m.episode_step, 0);
  c.AllAtLeast("episode_index", m.episode_index, 0);
  c.Flags("period_start", m.period_start);
  c.Flags("subgoal_tested", m.subgoal_tested);
  c.Flags("done", m.done);
  c.Flags("truncated", m.truncated);
  if (m.env_name.empty()) c.Fail(RejectReason::kRange, "env_name is empty, expected a name");
  return c.Take();
}

std::optional<DecodeError> CheckMessage(const WeightsFragment& m, const Expectations& expect) {
  Checker c(Label<WeightsFragment>(), expect);
  const Limits& lim = c.limits();
  c.Run(m.run_id);
  c.AtLeast("version", m.version, 1);
  c.AtLeast("learner_steps", m.learner_steps, 0);
  c.Range("fragment_count", m.fragment_count, 1, lim.max_fragments);
  c.Range("fragment_index", m.fragment_index, 0, std::max(m.fragment_count, 1) - 1);
  c.Range("total_bytes", m.total_bytes, 0,
          std::min<int64_t>(lim.max_weights_bytes,
                            int64_t{std::max(m.fragment_count, 0)} * kMaxFragmentPayload));
  if (m.total_bytes % 4 != 0) {
    c.Fail(RejectReason::kRange,
           Cat("total_bytes is ", m.total_bytes, ", expected a multiple of 4 (float32 values)"));
  }
  c.Range("payload_size", static_cast<int64_t>(m.payload.size()), 0,
          std::min<int64_t>(kMaxFragmentPayload, std::max<int64_t>(m.total_bytes, 0)));
  c.Range("num_nets", static_cast<int64_t>(m.net_names.size()), 0, lim.max_nets);
  c.Size("net_params", m.net_params.size(), static_cast<int64_t>(m.net_names.size()),
         "one per net name");
  c.AllAtLeast("net_params", m.net_params, 0);
  if (auto error = c.Take()) return error;
  // the nets' parameters must fill the whole payload exactly; the sum stops before it could
  // overflow, as soon as it passes the declared total
  const int64_t want = m.total_bytes / 4;
  int64_t floats = 0;
  bool over = false;
  for (const int64_t params : m.net_params) {
    if (params > want - floats) {
      over = true;
      break;
    }
    floats += params;
  }
  if (over) {
    c.Fail(RejectReason::kRange, Cat("net_params add up to more than total_bytes ", m.total_bytes,
                                     " allows (", want, " floats)"));
  } else if (floats != want) {
    c.Fail(RejectReason::kRange, Cat("net_params add up to ", floats, " floats (", floats * 4,
                                     " bytes), expected total_bytes ", m.total_bytes));
  }
  return c.Take();
}

std::optional<DecodeError> CheckMessage(const EpisodeSummary& m, const Expectations& expect) {
  Checker c(Label<EpisodeSummary>(), expect);
  c.Run(m.run_id);
  c.Size("info", m.info.size(), static_cast<int64_t>(m.info_names.size()), "one per info name");
  c.Range("num_info", static_cast<int64_t>(m.info_names.size()), 0, c.limits().max_named_values);
  c.Range("actor_id", m.actor_id, -1, c.limits().max_actors - 1);
  c.AtLeast("episode_index", m.episode_index, 0);
  c.AtLeast("weights_version", m.weights_version, -1);
  c.AtLeast("learner_steps", m.learner_steps, 0);
  c.AtLeast("actor_steps", m.actor_steps, 0);
  c.AtLeast("length", m.length, 0);
  c.AtLeast("target_index", m.target_index, -1);
  c.Finite("episode_return", m.episode_return);
  c.AllFinite("info", m.info);
  return c.Take();
}

std::optional<DecodeError> CheckMessage(const Metrics& m, const Expectations& expect) {
  Checker c(Label<Metrics>(), expect);
  c.Run(m.run_id);
  c.Size("values", m.values.size(), static_cast<int64_t>(m.names.size()), "one per name");
  c.Range("num_values", static_cast<int64_t>(m.names.size()), 0, c.limits().max_named_values);
  c.AtLeast("steps", m.steps, 0);
  c.AtLeast("episodes", m.episodes, 0);
  c.AtLeast("updates_worker", m.updates_worker, 0);
  c.AtLeast("updates_manager", m.updates_manager, 0);
  c.AtLeast("weights_version", m.weights_version, 0);
  c.AtLeast("replay_size", m.replay_size, 0);
  c.Finite("steps_per_s", m.steps_per_s);
  c.Finite("updates_per_s", m.updates_per_s);
  c.Finite("lambda", m.lambda);
  c.Finite("q_worker", m.q_worker);
  c.AllFinite("values", m.values);
  if (m.steps_per_s < 0 || m.updates_per_s < 0) {
    c.Fail(RejectReason::kRange, Cat("rates are ", m.steps_per_s, " steps/s and ", m.updates_per_s,
                                     " updates/s, expected >= 0"));
  }
  return c.Take();
}

std::optional<DecodeError> CheckMessage(const Heartbeat& m, const Expectations& expect) {
  Checker c(Label<Heartbeat>(), expect);
  const int64_t max_dim = c.limits().max_dim;
  c.Run(m.run_id);
  c.OneOf("role", m.role, {"learner", "actor", "eval", "coordinator"});
  c.OneOf("state", m.state, {"starting", "running", "waiting", "stopping"});
  c.Range("actor_id", m.actor_id, -1, c.limits().max_actors - 1);
  c.AtLeast("pid", m.pid, 0);
  c.Range("obs_dim", m.obs_dim, 0, max_dim);
  c.Range("context_dim", m.context_dim, 0, max_dim);
  c.Range("goal_dim", m.goal_dim, 0, max_dim);
  c.Range("action_dim", m.action_dim, 0, max_dim);
  c.AtLeast("steps", m.steps, 0);
  c.AtLeast("weights_version", m.weights_version, -1);
  c.Finite("rss_mb", m.rss_mb);
  if (m.rss_mb < 0) c.Fail(RejectReason::kRange, Cat("rss_mb is ", m.rss_mb, ", expected >= 0"));
  return c.Take();
}

std::optional<DecodeError> CheckMessage(const Control& m, const Expectations& expect) {
  Checker c(Label<Control>(), expect);
  const auto n = static_cast<int64_t>(m.actor_ids.size());
  c.Run(m.run_id);
  c.Range("command", static_cast<int>(m.command), 0, 2);
  c.Range("num_actors", n, 0, c.limits().max_actors);
  c.Size("actor_incarnations", m.actor_incarnations.size(), n, "one per actor id");
  c.Size("actor_ingested_steps", m.actor_ingested_steps.size(), n, "one per actor id");
  c.Size("credit_steps", m.credit_steps.size(), n, "one per actor id");
  c.AtLeast("learner_steps", m.learner_steps, 0);
  c.AtLeast("step_limit", m.step_limit, 0);
  c.AllAtLeast("actor_ids", m.actor_ids, 0);
  c.AllAtLeast("actor_ingested_steps", m.actor_ingested_steps, 0);
  c.AllAtLeast("credit_steps", m.credit_steps, -1);  // -1: the learner rejects that actor
  return c.Take();
}

std::optional<DecodeError> CheckMessage(const IngestRecord& m, const Expectations& expect) {
  Checker c(Label<IngestRecord>(), expect);
  const auto n = static_cast<int64_t>(m.actor_ids.size());
  c.Run(m.run_id);
  c.Range("num_chunks", n, 0, c.limits().max_ingest_chunks);
  c.Size("actor_incarnations", m.actor_incarnations.size(), n, "one per actor id");
  c.Size("seqs", m.seqs.size(), n, "one per actor id");
  c.AtLeast("record_index", m.record_index, 0);
  c.AtLeast("learner_steps", m.learner_steps, 0);
  c.AtLeast("updates_before", m.updates_before, 0);
  c.AtLeast("updates_after", m.updates_after, m.updates_before);
  c.AllAtLeast("actor_ids", m.actor_ids, 0);
  c.AllAtLeast("seqs", m.seqs, 0);
  return c.Take();
}

std::optional<DecodeError> CheckMessage(const ConfigMessage& m, const Expectations& expect) {
  Checker c(Label<ConfigMessage>(), expect);
  c.Run(m.run_id);
  c.Range("config_toml length", static_cast<int64_t>(m.config_toml.size()), 0,
          c.limits().max_text_bytes);
  return c.Take();
}

}  // namespace cher::transport
