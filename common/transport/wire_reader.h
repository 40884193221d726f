#pragma once
/// @file
/// Internal to the transport: the bounds-checked walk over received bytes (WireReader) and the
/// checks of decoded messages (Checker) that validation.cc runs from each message's description,
/// with the text helpers their rejections are written with.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "common/transport/validation.h"

namespace cher::transport::internal {

/// Quotes received text for an error message: printable ASCII kept, the rest escaped, cut at 48.
std::string Quote(std::string_view text);

/// A 64-bit value as 0x and 16 hex digits.
std::string Hex(uint64_t value);

/// Concatenates anything streamable.
template <typename... Parts>
std::string Cat(Parts&&... parts) {
  std::ostringstream out;
  (out << ... << std::forward<Parts>(parts));
  return out.str();
}

/// Bytes of one element of `kind`.
size_t ElementSize(WireKind kind);

/// The name of the cher LCM type whose fingerprint is `hash`, or nullptr.
const char* KnownTypeName(uint64_t hash);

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
  std::string_view type() const { return type_; }

  bool Fail(RejectReason reason, std::string message) {
    if (!error_) error_ = DecodeError{reason, Cat(type_, " ", message)};
    return false;
  }

  std::optional<DecodeError> TakeError() { return std::move(error_); }

  bool Fingerprint(uint64_t expected, std::string_view lcm_name) {
    if (bytes_.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
      return Fail(RejectReason::kLength, Cat("message is ", bytes_.size(), " bytes, over 2 GiB"));
    }
    uint64_t hash = 0;
    if (!Read("fingerprint", WireKind::kFingerprint, &hash)) return false;
    if (hash == expected) return true;
    if (const char* known = KnownTypeName(hash)) {
      return Fail(RejectReason::kFingerprint,
                  Cat("fingerprint ", Hex(hash), " is ", known, "'s, expected ", lcm_name, " (",
                      Hex(expected), ")"));
    }
    return Fail(RejectReason::kFingerprint,
                Cat("fingerprint is ", Hex(hash), ", expected ", lcm_name, " (", Hex(expected),
                    "): not a cher message, or built from other .lcm definitions"));
  }

  bool Int(const char* name, WireKind kind) {
    uint64_t unused = 0;
    return Read(name, kind, &unused);
  }

  /// Reads an int8 that stands for a bool; it must be 0 or 1, or the bool would lose it.
  bool Flag(const char* name) {
    uint64_t raw = 0;
    if (!Read(name, WireKind::kInt8, &raw)) return false;
    if (raw > 1) {
      return Fail(
          RejectReason::kRange,
          Cat(name, " is ", static_cast<int>(static_cast<int8_t>(raw)), ", expected 0 or 1"));
    }
    return true;
  }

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

  /// Reads a chunk dimension; it must lie in [0, max] and equal the expected one when given.
  bool Dimension(const char* name, int64_t max, std::optional<int32_t> expected, int64_t* out) {
    if (!Count(name, max, out, WireKind::kDimension)) return false;
    if (expected && *out != *expected) {
      return Fail(RejectReason::kDimensions, Cat(name, " is ", *out, ", expected ", *expected));
    }
    return true;
  }

  /// Reads a string: int32 length including the NUL, the characters, the NUL.
  bool String(const char* name, int64_t max_chars, std::string_view* out = nullptr) {
    return String(name, -1, max_chars, out);
  }

  /// Reads a string named `base`, or `base[index]` for an index >= 0 (the name is written out
  /// only for a rejection or a layout, so walking a valid message formats nothing).
  bool String(const char* base, int64_t index, int64_t max_chars, std::string_view* out) {
    auto name = [&] { return index < 0 ? std::string(base) : Cat(base, "[", index, "]"); };
    uint64_t raw = 0;
    if (!Read([&] { return name() + " length"; }, WireKind::kStringLength, &raw)) return false;
    const auto length = static_cast<int32_t>(static_cast<uint32_t>(raw));
    if (length < 1 || length - 1 > max_chars) {
      return Fail(RejectReason::kLength, Cat(name(), " length is ", length, ", expected 1..",
                                             max_chars + 1, " (characters plus NUL)"));
    }
    const size_t start = pos_;
    if (!Need(name, static_cast<uint64_t>(length))) return false;
    const auto* chars = reinterpret_cast<const char*>(bytes_.data() + start);
    const std::string_view text(chars, static_cast<size_t>(length - 1));
    if (chars[length - 1] != '\0') {
      return Fail(RejectReason::kLength,
                  Cat(name(), " (", length, " bytes) is not NUL-terminated"));
    }
    if (const size_t nul = text.find('\0'); nul != std::string_view::npos) {
      return Fail(RejectReason::kLength,
                  Cat(name(), " holds a NUL at character ", nul, " of ", length - 1));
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
      if (!String(name, i, max_chars, nullptr)) return false;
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
  // a field's name: text, or a function that writes it (called only when it is needed)
  template <typename Name>
  static std::string NameOf(const Name& name) {
    if constexpr (std::is_invocable_v<Name>) {
      return name();
    } else {
      return std::string(name);
    }
  }

  template <typename Name>
  bool Need(const Name& name, uint64_t size) {
    if (error_) return false;
    const size_t remaining = bytes_.size() - pos_;
    if (size > remaining) {
      return Fail(RejectReason::kTruncated,
                  Cat(NameOf(name), " needs ", size, " bytes at byte ", pos_, " but only ",
                      remaining, " remain of ", bytes_.size(), ": message truncated"));
    }
    return true;
  }

  /// Reads one big-endian scalar of `kind` into the low bits of `out`.
  template <typename Name>
  bool Read(const Name& name, WireKind kind, uint64_t* out) {
    const size_t size = ElementSize(kind);
    if (!Need(name, size)) return false;
    uint64_t value = 0;
    for (size_t i = 0; i < size; ++i) value = (value << 8) | bytes_[pos_ + i];
    Record(name, kind, pos_, size, size);
    pos_ += size;
    *out = value;
    return true;
  }

  template <typename Name>
  void Record(const Name& name, WireKind kind, size_t offset, size_t size, size_t element) {
    if (layout_ != nullptr) layout_->push_back({NameOf(name), kind, offset, size, element});
  }

  std::span<const uint8_t> bytes_;
  std::string_view type_;
  const Expectations& expect_;
  std::vector<WireField>* layout_;
  size_t pos_ = 0;
  std::optional<DecodeError> error_;
};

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

  bool failed() const { return error_.has_value(); }

  void OneOf(const char* field, const std::string& value,
             std::span<const std::string_view> allowed) {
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

}  // namespace cher::transport::internal
