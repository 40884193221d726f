#pragma once
/// @file
/// The vocabulary of a message description: one entry per field of an LCM type, in wire order,
/// naming the plain struct member it fills, its array shape, the limit that bounds it and the
/// checks a received value must pass. The transport walks, encodes, decodes and checks every
/// message from its description alone (common/transport/wire_format.h), and the LCM fingerprint
/// computed from a description (LcmFingerprint) must equal lcm-gen's for the .lcm file, so a
/// description cannot drift from its .lcm file unnoticed. No LCM here.

#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <vector>

namespace cher::fields {

/// Which receiver limit bounds a count, dimension or string (resolved against the receiver's
/// transport::Limits; kFragmentPayload is the one fixed by the format itself).
enum class Limit : uint8_t {
  kNone,
  kChunkSteps,
  kDim,
  kImageBytes,
  kNamedValues,
  kActors,
  kIngestChunks,
  kNets,
  kFragments,
  kFragmentPayload,
  kName,
  kText,
};

/// What a field is to the walk, the coder and the checks.
enum class Role : uint8_t {
  kValue,      ///< a scalar
  kRunId,      ///< the run_id string: a message of a foreign run is rejected
  kText,       ///< any other string
  kCount,      ///< an int32 that sizes later arrays and is a member itself (num_steps)
  kDimension,  ///< a count compared with the receiver's expected dimension of that name
  kLength,     ///< an int32 count that is the size of a vector member (num_info of info_names)
  kArray,      ///< an array of values, row-major, one flat vector member
  kStrings,    ///< an array of strings
};

/// No bound.
inline constexpr int64_t kUnbounded = std::numeric_limits<int64_t>::min();

/// Range and content checks of a received value (of every element, for an array).
struct Checks {
  int64_t min = kUnbounded;        ///< lowest value allowed
  int64_t max = kUnbounded;        ///< highest value allowed (kUnbounded: none, unless max_limit)
  Limit max_limit = Limit::kNone;  ///< highest allowed is this limit plus max_offset
  int64_t max_offset = 0;
  bool finite = false;                       ///< floating-point values must be finite
  bool flag = false;                         ///< int8 values must be 0 or 1
  bool non_empty = false;                    ///< a string must not be empty
  const std::string_view* one_of = nullptr;  ///< a string must be one of these
  size_t one_of_count = 0;
};

/// One field of a message of plain struct `S`; `M` is the member's type (for kLength, the sized
/// vector's type). Built by the functions below, refined by the check methods.
template <typename S, typename M>
struct Field {
  using Struct = S;
  using Member = M;

  Role role = Role::kValue;
  const char* name = "";
  M S::*member = nullptr;
  const char* rows = nullptr;  ///< arrays: the count field that gives the rows
  const char* cols = nullptr;  ///< 2-D arrays: the count field that gives the columns
  Limit limit = Limit::kNone;  ///< counts, dimensions, lengths and strings
  const char* per = nullptr;   ///< lengths: what each entry is one of ("actor id")
  Checks checks;

  /// Demands value >= lo.
  constexpr Field AtLeast(int64_t lo) const {
    Field f = *this;
    f.checks.min = lo;
    return f;
  }
  /// Demands lo <= value <= hi.
  constexpr Field Range(int64_t lo, int64_t hi) const { return Bounded(lo, hi, Limit::kNone, 0); }
  /// Demands lo <= value <= the receiver's `bound` + offset.
  constexpr Field Range(int64_t lo, Limit bound, int64_t offset = 0) const {
    return Bounded(lo, kUnbounded, bound, offset);
  }
  /// Demands finite floating-point values.
  constexpr Field Finite() const {
    Field f = *this;
    f.checks.finite = true;
    return f;
  }
  /// Demands 0 or 1.
  constexpr Field Flags() const {
    Field f = *this;
    f.checks.flag = true;
    return f;
  }
  /// Demands a non-empty string.
  constexpr Field NonEmpty() const {
    Field f = *this;
    f.checks.non_empty = true;
    return f;
  }
  /// Demands lo <= value <= hi, or <= `bound` + offset when a bound is named (Range's body).
  constexpr Field Bounded(int64_t lo, int64_t hi, Limit bound, int64_t offset) const {
    Field f = AtLeast(lo);
    f.checks.max = hi;
    f.checks.max_limit = bound;
    f.checks.max_offset = offset;
    return f;
  }
  /// Demands one of `allowed` (an array that outlives the description).
  template <size_t N>
  constexpr Field OneOf(const std::string_view (&allowed)[N]) const {
    Field f = *this;
    f.checks.one_of = allowed;
    f.checks.one_of_count = N;
    return f;
  }
};

/// The fields of another message type, inline, without its fingerprint (LCM's nested struct).
template <typename Message>
struct Nested {
  const char* name = "";
};

namespace internal {

template <typename S, typename M>
constexpr Field<S, M> Make(Role role, const char* name, M S::*member, Limit limit = Limit::kNone) {
  Field<S, M> f;
  f.role = role;
  f.name = name;
  f.member = member;
  f.limit = limit;
  return f;
}

}  // namespace internal

/// A scalar member.
template <typename S, typename M>
constexpr Field<S, M> Value(const char* name, M S::*member) {
  return internal::Make(Role::kValue, name, member);
}
/// The run_id string member.
template <typename S>
constexpr Field<S, std::string> RunId(std::string S::*member) {
  return internal::Make(Role::kRunId, "run_id", member, Limit::kName);
}
/// A string member of at most `limit` characters.
template <typename S>
constexpr Field<S, std::string> Text(const char* name, std::string S::*member, Limit limit) {
  return internal::Make(Role::kText, name, member, limit);
}
/// An int32 member that sizes later arrays, at most `limit`.
template <typename S>
constexpr Field<S, int32_t> Count(const char* name, int32_t S::*member, Limit limit) {
  return internal::Make(Role::kCount, name, member, limit);
}
/// A dimension member, at most `limit`, equal to the receiver's expectation of that name.
template <typename S>
constexpr Field<S, int32_t> Dimension(const char* name, int32_t S::*member, Limit limit) {
  return internal::Make(Role::kDimension, name, member, limit);
}
/// A count that is the size of `sized`, at most `limit`; arrays it sizes hold one entry per `per`.
template <typename S, typename V>
constexpr Field<S, V> LengthOf(const char* name, V S::*sized, Limit limit, const char* per) {
  Field<S, V> f = internal::Make(Role::kLength, name, sized, limit);
  f.per = per;
  return f;
}
/// An array of `rows` (× `cols`) values, row-major in one vector member.
template <typename S, typename T>
constexpr Field<S, std::vector<T>> Array(const char* name, std::vector<T> S::*member,
                                         const char* rows, const char* cols = nullptr) {
  Field<S, std::vector<T>> f = internal::Make(Role::kArray, name, member);
  f.rows = rows;
  f.cols = cols;
  return f;
}
/// An array of `rows` strings of at most `limit` characters each.
template <typename S>
constexpr Field<S, std::vector<std::string>> Strings(const char* name,
                                                     std::vector<std::string> S::*member,
                                                     const char* rows, Limit limit) {
  Field<S, std::vector<std::string>> f = internal::Make(Role::kStrings, name, member, limit);
  f.rows = rows;
  return f;
}

/// The value type a field's elements have in the plain struct (a vector's element type).
template <typename M>
struct ElementOf {
  using type = M;
};
template <typename T>
struct ElementOf<std::vector<T>> {
  using type = T;
};

/// The LCM primitive type name of a plain member type: bools and enums travel as int8_t.
template <typename T>
constexpr std::string_view LcmTypeName() {
  if constexpr (std::is_same_v<T, std::string>) {
    return "string";
  } else if constexpr (std::is_same_v<T, uint8_t>) {
    return "byte";
  } else if constexpr (std::is_same_v<T, float>) {
    return "float";
  } else if constexpr (std::is_same_v<T, double>) {
    return "double";
  } else if constexpr (std::is_same_v<T, int64_t>) {
    return "int64_t";
  } else if constexpr (std::is_same_v<T, int32_t>) {
    return "int32_t";
  } else {
    static_assert(std::is_same_v<T, int8_t> || std::is_same_v<T, bool> || std::is_enum_v<T>,
                  "no LCM type for this member type");
    return "int8_t";
  }
}

namespace internal {

// lcm-gen's hash: 64-bit, with an arithmetic shift right, kept unsigned here so that constant
// evaluation never meets signed overflow
constexpr uint64_t HashUpdate(uint64_t v, int8_t c) {
  const uint64_t shifted = (v >> 55) | ((v >> 63) != 0 ? ~uint64_t{0} << 9 : 0);
  return ((v << 8) ^ shifted) + static_cast<uint64_t>(static_cast<int64_t>(c));
}

constexpr uint64_t HashString(uint64_t v, std::string_view s) {
  v = HashUpdate(v, static_cast<int8_t>(s.size()));
  for (const char c : s) v = HashUpdate(v, static_cast<int8_t>(c));
  return v;
}

constexpr uint64_t Rotate(uint64_t hash) { return (hash << 1) + ((hash >> 63) & 1); }

template <typename S, typename M>
constexpr uint64_t HashField(uint64_t v, const Field<S, M>& f, uint64_t* /*nested*/) {
  v = HashString(v, f.name);
  if (f.role == Role::kLength) {
    v = HashString(v, "int32_t");
  } else {
    v = HashString(v, LcmTypeName<typename ElementOf<M>::type>());
  }
  const int dims = f.rows == nullptr ? 0 : (f.cols == nullptr ? 1 : 2);
  v = HashUpdate(v, static_cast<int8_t>(dims));
  for (const char* dim : {f.rows, f.cols}) {
    if (dim == nullptr) continue;
    v = HashUpdate(v, 1);  // a variable-size dimension
    v = HashString(v, dim);
  }
  return v;
}

template <typename Message>
constexpr uint64_t Fingerprint();

template <typename Inner>
constexpr uint64_t HashField(uint64_t v, const Nested<Inner>& f, uint64_t* nested) {
  *nested += Fingerprint<Inner>();
  v = HashString(v, f.name);
  return HashUpdate(v, 0);  // no dimensions; a compound type's name is not hashed
}

template <typename Message>
constexpr uint64_t Fingerprint() {
  uint64_t nested = 0;
  const uint64_t base = std::apply(
      [&nested](const auto&... field) {
        uint64_t v = 0x12345678;
        ((v = HashField(v, field, &nested)), ...);
        return v;
      },
      Message::kFields);
  return Rotate(base + nested);
}

}  // namespace internal

/// The LCM fingerprint of a described message, as lcm-gen computes it from the .lcm file: the
/// field names, primitive types and array dimensions in order, nested types included.
template <typename Message>
constexpr uint64_t LcmFingerprint() {
  return internal::Fingerprint<Message>();
}

}  // namespace cher::fields
