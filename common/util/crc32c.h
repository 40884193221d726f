#pragma once
/// @file
/// CRC-32C (Castagnoli), the checksum of the journal's seals and the checkpoints' sections: the
/// SSE4.2 crc32 instruction where the CPU has it, a table otherwise; both give the same value.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace cher {

/// Extends `crc` (the value of the bytes before, 0 for none) over `bytes`.
uint32_t Crc32c(std::span<const uint8_t> bytes, uint32_t crc = 0);
inline uint32_t Crc32c(std::string_view bytes, uint32_t crc = 0) {
  return Crc32c({reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()}, crc);
}

namespace internal {
/// The table form alone, so tests can hold the two forms against each other.
uint32_t Crc32cPortable(std::span<const uint8_t> bytes, uint32_t crc);
}  // namespace internal

}  // namespace cher
