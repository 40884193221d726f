#pragma once
/// @file
/// Minimal binary serialization for checkpoints: plain values, strings and vectors written in the
/// host's byte order (cher runs on x86-64), read back with size checks so a damaged file is an
/// error, never a giant allocation.

#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <type_traits>
#include <vector>

#include "common/util/check.h"

namespace cher {

/// Writes values to a binary stream.
class BinaryWriter {
 public:
  explicit BinaryWriter(std::ostream* out) : out_(out) {}

  /// Writes a trivially copyable value.
  template <typename T>
  void Write(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_->write(reinterpret_cast<const char*>(&value), sizeof(T));
  }

  /// Writes `count` trivially copyable values after their count.
  template <typename T>
  void WriteArray(const T* data, int64_t count) {
    static_assert(std::is_trivially_copyable_v<T>);
    Write<int64_t>(count);
    out_->write(reinterpret_cast<const char*>(data),
                static_cast<std::streamsize>(count * sizeof(T)));
  }

  template <typename T>
  void WriteVector(const std::vector<T>& values) {
    WriteArray(values.data(), static_cast<int64_t>(values.size()));
  }

  void WriteString(const std::string& s) { WriteArray(s.data(), static_cast<int64_t>(s.size())); }

  /// A section tag, checked by BinaryReader::ExpectTag, so a misaligned read fails loudly.
  void WriteTag(const char* tag) { WriteString(tag); }

  /// @throws cher::Error when the stream has failed.
  void Check() const { CHER_THROW_UNLESS(out_->good(), "checkpoint write failed"); }

 private:
  std::ostream* out_;
};

/// Reads what BinaryWriter wrote.
class BinaryReader {
 public:
  /// `max_array_bytes` bounds any single array, guarding against damaged length fields.
  explicit BinaryReader(std::istream* in, int64_t max_array_bytes = int64_t{1} << 32)
      : in_(in), max_array_bytes_(max_array_bytes) {}

  template <typename T>
  T Read() {
    static_assert(std::is_trivially_copyable_v<T>);
    T value{};
    in_->read(reinterpret_cast<char*>(&value), sizeof(T));
    CHER_THROW_UNLESS(in_->good(), "checkpoint truncated reading a ", sizeof(T), "-byte value");
    return value;
  }

  /// Reads an array of exactly `expected` values (or any count when expected < 0) into `data`.
  template <typename T>
  int64_t ReadArrayInto(T* data, int64_t expected) {
    const int64_t count = Read<int64_t>();
    CHER_THROW_UNLESS(count >= 0 && count * static_cast<int64_t>(sizeof(T)) <= max_array_bytes_,
                      "checkpoint array length ", count, " is invalid");
    CHER_THROW_UNLESS(expected < 0 || count == expected, "checkpoint array has ", count,
                      " values, expected ", expected);
    in_->read(reinterpret_cast<char*>(data), static_cast<std::streamsize>(count * sizeof(T)));
    CHER_THROW_UNLESS(in_->good(), "checkpoint truncated in an array of ", count, " values");
    return count;
  }

  template <typename T>
  std::vector<T> ReadVector() {
    const std::streampos start = in_->tellg();
    const int64_t count = Read<int64_t>();
    CHER_THROW_UNLESS(count >= 0 && count * static_cast<int64_t>(sizeof(T)) <= max_array_bytes_,
                      "checkpoint array length ", count, " is invalid");
    in_->seekg(start);
    std::vector<T> values(static_cast<size_t>(count));
    ReadArrayInto(values.data(), count);
    return values;
  }

  std::string ReadString() {
    const std::vector<char> chars = ReadVector<char>();
    return std::string(chars.begin(), chars.end());
  }

  /// @throws cher::Error unless the next value is the tag `tag`.
  void ExpectTag(const char* tag) {
    const std::string got = ReadString();
    CHER_THROW_UNLESS(got == tag, "checkpoint section '", got, "' where '", tag, "' was expected");
  }

 private:
  std::istream* in_;
  int64_t max_array_bytes_;
};

}  // namespace cher
