#pragma once
/// @file
/// Internal to the transport: what is done to every message, written once and driven by the
/// message's description (common/messages/message_fields.h): the walk that validates received
/// bytes, the checks of a decoded message, the encoder and the decoder. Arrays go straight
/// between the bytes and the plain struct's flat vectors, with no copy in between.

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <vector>

#include "common/messages/message_fields.h"
#include "common/transport/wire_reader.h"
#include "common/util/check.h"

namespace cher::transport::internal {

namespace fd = cher::fields;

template <typename Message, typename Fn>
bool ForEachField(Fn& fn);

template <typename Field, typename Fn>
bool VisitField(const Field& field, Fn& fn) {
  return fn(field);
}

template <typename Inner, typename Fn>
bool VisitField(const fd::Nested<Inner>&, Fn& fn) {
  return ForEachField<Inner>(fn);
}

/// Calls `fn` on each field of `Message` in wire order, a nested message's fields in its place,
/// while `fn` returns true; returns whether every call did.
template <typename Message, typename Fn>
bool ForEachField(Fn& fn) {
  return std::apply([&fn](const auto&... field) { return (VisitField(field, fn) && ...); },
                    Message::kFields);
}

/// The member type and element type of a field.
template <typename Field>
using MemberOf = typename std::decay_t<Field>::Member;
template <typename Field>
using ElementTypeOf = typename fd::ElementOf<MemberOf<Field>>::type;

/// How values of plain type `T` travel.
template <typename T>
constexpr WireKind KindOf() {
  if constexpr (std::is_same_v<T, float>) {
    return WireKind::kFloat32;
  } else if constexpr (std::is_same_v<T, double>) {
    return WireKind::kFloat64;
  } else if constexpr (std::is_same_v<T, int64_t>) {
    return WireKind::kInt64;
  } else if constexpr (std::is_same_v<T, int32_t>) {
    return WireKind::kInt32;
  } else if constexpr (std::is_same_v<T, uint8_t>) {
    return WireKind::kByte;
  } else {
    return WireKind::kInt8;  // int8, bools and enums
  }
}

/// The receiver's value of `limit`.
int64_t LimitValue(const Limits& limits, fd::Limit limit);

/// What the receiver expects of the dimension called `name`, when it expects anything.
std::optional<int32_t> ExpectedDimension(const Expectations& expect, std::string_view name);

/// The counts and dimensions of one message by name, with what a count's entries are one of.
class Counts {
 public:
  void Set(std::string_view name, int64_t value, const char* per = nullptr) {
    for (size_t i = 0; i < size_; ++i) {
      if (entries_[i].name == name) {
        entries_[i].value = value;
        return;
      }
    }
    CHER_DEMAND(size_ < entries_.size());
    entries_[size_++] = {name, value, per};
  }
  std::optional<int64_t> Find(std::string_view name) const {
    for (size_t i = 0; i < size_; ++i) {
      if (entries_[i].name == name) return entries_[i].value;
    }
    return std::nullopt;
  }
  /// Elements of an array of `rows` (× `cols`), both counts met before it.
  int64_t Elements(const char* rows, const char* cols) const {
    return *Find(rows) * (cols == nullptr ? 1 : *Find(cols));
  }
  /// Why an array holds Elements(rows, cols) values, for messages: "num_steps x obs_dim",
  /// "one per actor id" or "num_steps".
  std::string Why(const char* rows, const char* cols) const {
    if (cols != nullptr) return Cat(rows, " x ", cols);
    for (size_t i = 0; i < size_; ++i) {
      if (entries_[i].name == rows && entries_[i].per != nullptr) {
        return Cat("one per ", entries_[i].per);
      }
    }
    return rows;
  }

 private:
  struct Entry {
    std::string_view name;
    int64_t value = 0;
    const char* per = nullptr;
  };
  std::array<Entry, 12> entries_{};
  size_t size_ = 0;
};

/// The counts of a plain message: count and dimension members, and the sizes lengths stand for.
template <typename Message>
Counts CountsOf(const typename Message::Plain& m) {
  Counts counts;
  auto visit = [&](const auto& field) {
    if constexpr (std::is_same_v<MemberOf<decltype(field)>, int32_t>) {
      if (field.role == fd::Role::kCount || field.role == fd::Role::kDimension) {
        counts.Set(field.name, m.*field.member);
      }
    }
    if constexpr (requires { (m.*field.member).size(); }) {
      if (field.role == fd::Role::kLength) {
        counts.Set(field.name, static_cast<int64_t>((m.*field.member).size()), field.per);
      }
    }
    return true;
  };
  ForEachField<Message>(visit);
  return counts;
}

/// Walks the fields of `Message` (after its fingerprint) over received bytes, checking every
/// length against the bytes that remain, the receiver's limits and expected dimensions.
template <typename Message>
bool WalkFields(WireReader& r) {
  Counts counts;
  auto visit = [&r, &counts](const auto& field) -> bool {
    using M = MemberOf<decltype(field)>;
    const int64_t limit = LimitValue(r.limits(), field.limit);
    int64_t value = 0;
    switch (field.role) {
      case fd::Role::kValue:
        if constexpr (std::is_same_v<M, bool>) return r.Flag(field.name);
        return r.Int(field.name, KindOf<M>());
      case fd::Role::kRunId:
        return r.RunId();
      case fd::Role::kText:
        return r.String(field.name, limit);
      case fd::Role::kCount:
      case fd::Role::kLength:
        if (!r.Count(field.name, limit, &value)) return false;
        if (const auto earlier = counts.Find(field.name); earlier && *earlier != value) {
          return r.Fail(
              RejectReason::kDimensions,
              Cat(field.name, " is ", value, ", expected the nested ", r.type(), "'s ", *earlier));
        }
        counts.Set(field.name, value);
        return true;
      case fd::Role::kDimension:
        if (!r.Dimension(field.name, limit, ExpectedDimension(r.expect(), field.name), &value)) {
          return false;
        }
        counts.Set(field.name, value);
        return true;
      case fd::Role::kArray:
        return r.Array(field.name, KindOf<ElementTypeOf<decltype(field)>>(),
                       counts.Elements(field.rows, field.cols));
      case fd::Role::kStrings:
        return r.Strings(field.name, *counts.Find(field.rows), limit);
    }
    return false;
  };
  return ForEachField<Message>(visit);
}

/// Checks one value (or, with `index`, one element) against a field's checks; the field's name
/// is formatted only for a failure, so that checking a valid chunk allocates nothing.
template <typename T>
void CheckValue(Checker& c, const char* name, const fd::Checks& k, T raw, const Limits& limits,
                std::optional<size_t> index = std::nullopt) {
  auto label = [&] { return index ? Cat(name, "[", *index, "]") : std::string(name); };
  if constexpr (std::is_floating_point_v<T>) {
    if (k.finite && !std::isfinite(raw)) {
      c.Fail(RejectReason::kNonFinite, Cat(label(), " is ", raw, ", expected a finite value"));
    }
  } else if constexpr (!std::is_same_v<T, bool>) {
    int64_t value = 0;
    if constexpr (std::is_enum_v<T>) {
      value = static_cast<int64_t>(static_cast<std::underlying_type_t<T>>(raw));
    } else {
      value = static_cast<int64_t>(raw);
    }
    if (k.flag && value != 0 && value != 1) {
      c.Fail(RejectReason::kRange, Cat(label(), " is ", value, ", expected 0 or 1"));
    }
    int64_t hi = k.max;
    if (k.max_limit != fd::Limit::kNone) hi = LimitValue(limits, k.max_limit) + k.max_offset;
    if (k.min != fd::kUnbounded && value < k.min) {
      c.Fail(RejectReason::kRange, hi != fd::kUnbounded
                                       ? Cat(label(), " is ", value, ", expected ", k.min, "..", hi)
                                       : Cat(label(), " is ", value, ", expected >= ", k.min));
    } else if (hi != fd::kUnbounded && value > hi) {
      c.Fail(RejectReason::kRange, Cat(label(), " is ", value, ", expected ", k.min, "..", hi));
    }
  }
}

/// The index of the first element of `values` that fails `k`, if any: one tight loop per check,
/// so that checking a chunk's arrays costs little beside decoding them.
template <typename T>
std::optional<size_t> FirstFailing(const fd::Checks& k, const std::vector<T>& values,
                                   const Limits& limits) {
  if constexpr (std::is_floating_point_v<T>) {
    if (!k.finite) return std::nullopt;
    for (size_t i = 0; i < values.size(); ++i) {
      if (!std::isfinite(values[i])) return i;
    }
  } else if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    int64_t lo = k.min == fd::kUnbounded ? std::numeric_limits<int64_t>::min() : k.min;
    int64_t hi = k.max == fd::kUnbounded ? std::numeric_limits<int64_t>::max() : k.max;
    if (k.max_limit != fd::Limit::kNone) hi = LimitValue(limits, k.max_limit) + k.max_offset;
    if (k.flag) {
      lo = std::max<int64_t>(lo, 0);
      hi = std::min<int64_t>(hi, 1);
    }
    if (lo == std::numeric_limits<int64_t>::min() && hi == std::numeric_limits<int64_t>::max()) {
      return std::nullopt;
    }
    for (size_t i = 0; i < values.size(); ++i) {
      const auto value = static_cast<int64_t>(values[i]);
      if (value < lo || value > hi) return i;
    }
  }
  return std::nullopt;
}

/// Checks a string field: its length against its limit, then emptiness and allowed values.
void CheckText(Checker& c, const char* name, const fd::Checks& k, const std::string& text,
               int64_t max_chars);

/// Checks a decoded (or locally built) message against its description: run and dimensions
/// first, then every array's size (the value checks rely on them), then every value.
template <typename Message>
void CheckFields(Checker& c, const typename Message::Plain& m, const Expectations& expect) {
  const Counts counts = CountsOf<Message>(m);
  const Limits& limits = expect.limits;
  auto shapes = [&](const auto& field) {
    if constexpr (std::is_same_v<MemberOf<decltype(field)>, std::string>) {
      if (field.role == fd::Role::kRunId) c.Run(m.*field.member);
    }
    if constexpr (std::is_same_v<MemberOf<decltype(field)>, int32_t>) {
      const int32_t value = m.*field.member;
      if (field.role == fd::Role::kDimension) {
        const int64_t max = LimitValue(limits, field.limit);
        if (value < 0 || value > max) {
          c.Fail(RejectReason::kDimensions, Cat(field.name, " is ", value, ", expected 0..", max));
        }
        const auto want = ExpectedDimension(expect, field.name);
        if (want && value != *want) {
          c.Fail(RejectReason::kDimensions, Cat(field.name, " is ", value, ", expected ", *want));
        }
      }
      if (field.role == fd::Role::kCount) CheckValue(c, field.name, field.checks, value, limits);
    }
    return true;
  };
  auto sizes = [&](const auto& field) {
    if constexpr (requires { (m.*field.member).size(); }) {
      const auto size = (m.*field.member).size();
      if (field.role == fd::Role::kArray || field.role == fd::Role::kStrings) {
        const int64_t expected = counts.Elements(field.rows, field.cols);
        if (size != static_cast<size_t>(expected)) {
          c.Size(field.name, size, expected, counts.Why(field.rows, field.cols).c_str());
        }
      }
      if (field.role == fd::Role::kLength) {
        c.Range(field.name, static_cast<int64_t>(size), 0, LimitValue(limits, field.limit));
      }
    }
    return true;
  };
  auto values = [&](const auto& field) {
    using M = MemberOf<decltype(field)>;
    if constexpr (std::is_same_v<M, std::string>) {
      CheckText(c, field.name, field.checks, m.*field.member, LimitValue(limits, field.limit));
    } else if constexpr (std::is_same_v<M, std::vector<std::string>>) {
      if (field.role == fd::Role::kStrings) {
        const int64_t max_chars = LimitValue(limits, field.limit);
        for (const std::string& text : m.*field.member) {
          CheckText(c, field.name, field.checks, text, max_chars);
        }
      }
    } else if constexpr (requires { (m.*field.member).size(); }) {
      if (field.role == fd::Role::kArray) {
        const auto& array = m.*field.member;
        const std::optional<size_t> bad = FirstFailing(field.checks, array, limits);
        if (bad) CheckValue(c, field.name, field.checks, array[*bad], limits, *bad);
      }
    } else if (field.role == fd::Role::kValue) {
      CheckValue(c, field.name, field.checks, m.*field.member, limits);
    }
    return true;
  };
  ForEachField<Message>(shapes);
  if (c.failed()) return;
  ForEachField<Message>(sizes);
  if (c.failed()) return;
  ForEachField<Message>(values);
}

/// The bits of a plain value as the unsigned integer of its wire size (bools and enums: int8).
template <typename T>
auto WireBits(T value) {
  if constexpr (std::is_same_v<T, bool>) {
    return static_cast<uint8_t>(value ? 1 : 0);
  } else if constexpr (std::is_enum_v<T>) {
    return static_cast<uint8_t>(static_cast<std::underlying_type_t<T>>(value));
  } else {
    using U = std::conditional_t<sizeof(T) == 1, uint8_t,
                                 std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>>;
    return std::bit_cast<U>(value);
  }
}

/// The plain value of `T` whose wire bits are `bits`.
template <typename T, typename U>
T FromWireBits(U bits) {
  if constexpr (std::is_same_v<T, bool>) {
    return bits != 0;
  } else if constexpr (std::is_enum_v<T>) {
    return static_cast<T>(static_cast<std::underlying_type_t<T>>(bits));
  } else {
    return std::bit_cast<T>(bits);
  }
}

/// Swaps an unsigned integer between big-endian and this machine's (little-endian) order.
template <typename U>
U SwapBytes(U bits) {
  if constexpr (sizeof(U) == 1) {
    return bits;
  } else if constexpr (sizeof(U) == 4) {
    return __builtin_bswap32(bits);
  } else {
    return __builtin_bswap64(bits);
  }
}

static_assert(std::endian::native == std::endian::little, "the coder swaps to big-endian");

/// Big-endian writes into a buffer sized beforehand.
class ByteWriter {
 public:
  explicit ByteWriter(uint8_t* out) : out_(out) {}
  template <typename T>
  void Put(T value) {
    const auto bits = SwapBytes(WireBits(value));
    std::memcpy(out_, &bits, sizeof(bits));
    out_ += sizeof(bits);
  }
  /// Writes every element of an array, one memcpy for 1-byte types.
  template <typename T>
  void PutArray(const std::vector<T>& values) {
    if constexpr (sizeof(T) == 1 && !std::is_same_v<T, bool>) {
      if (!values.empty()) std::memcpy(out_, values.data(), values.size());
      out_ += values.size();
    } else {
      for (const T value : values) Put(value);
    }
  }
  void PutString(const std::string& text) {
    Put(static_cast<int32_t>(text.size() + 1));
    std::memcpy(out_, text.data(), text.size());
    out_ += text.size();
    *out_++ = 0;
  }
  uint8_t* position() const { return out_; }

 private:
  uint8_t* out_;
};

/// Big-endian reads of bytes that a walk has already proven long enough.
class ByteReader {
 public:
  explicit ByteReader(const uint8_t* in) : in_(in) {}
  template <typename T>
  T Get() {
    decltype(WireBits(T{})) bits;
    std::memcpy(&bits, in_, sizeof(bits));
    in_ += sizeof(bits);
    return FromWireBits<T>(SwapBytes(bits));
  }
  /// Reads every element of an array already sized, one memcpy for 1-byte types.
  template <typename T>
  void GetArray(std::vector<T>* values) {
    if constexpr (sizeof(T) == 1 && !std::is_same_v<T, bool>) {
      if (!values->empty()) std::memcpy(values->data(), in_, values->size());
      in_ += values->size();
    } else {
      for (T& value : *values) value = Get<T>();
    }
  }
  void GetString(std::string* text) {
    const auto length = static_cast<size_t>(Get<int32_t>());  // the walk proved it >= 1
    text->assign(reinterpret_cast<const char*>(in_), length - 1);
    in_ += length;
  }
  const uint8_t* position() const { return in_; }

 private:
  const uint8_t* in_;
};

/// Bytes one plain value of `T` takes on the wire.
template <typename T>
constexpr size_t WireSize() {
  return ElementSize(KindOf<T>());
}

/// Strings are encoded by strlen: one holding a NUL would silently lose its tail.
void DemandNoNul(const std::string& text, std::string_view type, const char* field);

/// Encodes a plain message as `Message`, fingerprint first. @throws cher::Error when an array's
/// size disagrees with its counts, a count is negative or over what an int32 (or the format)
/// holds, or a string holds a NUL.
template <typename Message>
std::vector<uint8_t> EncodeFields(const typename Message::Plain& m) {
  const std::string_view type = Message::kLabel;
  const Counts counts = CountsOf<Message>(m);
  size_t size = 8;
  auto measure = [&](const auto& field) {
    using M = MemberOf<decltype(field)>;
    if constexpr (std::is_same_v<M, std::string>) {
      DemandNoNul(m.*field.member, type, field.name);
      size += 4 + (m.*field.member).size() + 1;
    } else if constexpr (requires { (m.*field.member).size(); }) {
      const auto& member = m.*field.member;
      if (field.role == fd::Role::kLength) {
        const int64_t most = field.limit == fd::Limit::kFragmentPayload
                                 ? int64_t{kMaxFragmentPayload}
                                 : int64_t{std::numeric_limits<int32_t>::max()};
        CHER_THROW_UNLESS(static_cast<int64_t>(member.size()) <= most, type, " ", field.name,
                          " is ", member.size(), ", expected 0..", most);
        size += 4;
        return true;
      }
      const int64_t expected = counts.Elements(field.rows, field.cols);
      CHER_THROW_UNLESS(static_cast<int64_t>(member.size()) == expected, type, " ", field.name,
                        " holds ", member.size(), " values, expected ", expected, " (",
                        counts.Why(field.rows, field.cols), ")");
      if constexpr (std::is_same_v<M, std::vector<std::string>>) {
        for (const std::string& text : member) {
          DemandNoNul(text, type, field.name);
          size += 4 + text.size() + 1;
        }
      } else {
        size += member.size() * WireSize<ElementTypeOf<decltype(field)>>();
      }
    } else {
      if constexpr (std::is_same_v<M, int32_t>) {
        if (field.role == fd::Role::kCount || field.role == fd::Role::kDimension) {
          CHER_THROW_UNLESS(m.*field.member >= 0, type, " ", field.name, " is ", m.*field.member,
                            ", expected >= 0");
        }
      }
      size += WireSize<M>();
    }
    return true;
  };
  ForEachField<Message>(measure);
  std::vector<uint8_t> bytes(size);
  ByteWriter w(bytes.data());
  w.Put(fd::LcmFingerprint<Message>());
  auto write = [&](const auto& field) {
    using M = MemberOf<decltype(field)>;
    const auto& member = m.*field.member;
    if constexpr (std::is_same_v<M, std::string>) {
      w.PutString(member);
    } else if constexpr (requires { member.size(); }) {
      if (field.role == fd::Role::kLength) {
        w.Put(static_cast<int32_t>(member.size()));
      } else if constexpr (std::is_same_v<M, std::vector<std::string>>) {
        for (const std::string& text : member) w.PutString(text);
      } else {
        w.PutArray(member);
      }
    } else {
      w.Put(member);
    }
    return true;
  };
  ForEachField<Message>(write);
  CHER_DEMAND(w.position() == bytes.data() + bytes.size());
  return bytes;
}

/// Decodes bytes that WalkFields<Message> accepted into `out`, straight into its vectors.
template <typename Message>
void DecodeFields(std::span<const uint8_t> bytes, typename Message::Plain* out) {
  ByteReader r(bytes.data() + 8);
  Counts counts;
  auto read = [&](const auto& field) {
    using M = MemberOf<decltype(field)>;
    auto& member = out->*field.member;
    if constexpr (std::is_same_v<M, std::string>) {
      r.GetString(&member);
    } else if constexpr (requires { member.size(); }) {
      if (field.role == fd::Role::kLength) {
        counts.Set(field.name, r.Get<int32_t>());
        return true;
      }
      member.resize(static_cast<size_t>(counts.Elements(field.rows, field.cols)));
      if constexpr (std::is_same_v<M, std::vector<std::string>>) {
        for (std::string& text : member) r.GetString(&text);
      } else {
        r.GetArray(&member);
      }
    } else {
      member = r.Get<M>();
      if constexpr (std::is_same_v<M, int32_t>) {
        if (field.role == fd::Role::kCount || field.role == fd::Role::kDimension) {
          counts.Set(field.name, member);
        }
      }
    }
    return true;
  };
  ForEachField<Message>(read);
  CHER_DEMAND(r.position() == bytes.data() + bytes.size());
}

}  // namespace cher::transport::internal
