#include "common/nn/serialize.h"

#include <bit>
#include <cstring>

#include "common/util/check.h"

namespace cher::nn {

void AppendFloatsLe(std::span<const float> values, std::vector<uint8_t>* bytes) {
  CHER_THROW_UNLESS(bytes != nullptr, "AppendFloatsLe needs an output vector");
  const size_t start = bytes->size();
  bytes->resize(start + 4 * values.size());
  uint8_t* out = bytes->data() + start;
  if constexpr (std::endian::native == std::endian::little) {
    if (!values.empty()) std::memcpy(out, values.data(), 4 * values.size());
  } else {
    for (size_t i = 0; i < values.size(); ++i) {
      const uint32_t word = std::bit_cast<uint32_t>(values[i]);
      for (int b = 0; b < 4; ++b) out[4 * i + b] = static_cast<uint8_t>(word >> (8 * b));
    }
  }
}

std::vector<uint8_t> FloatsToLeBytes(std::span<const float> values) {
  std::vector<uint8_t> bytes;
  AppendFloatsLe(values, &bytes);
  return bytes;
}

void LeBytesToFloats(std::span<const uint8_t> bytes, std::span<float> values) {
  CHER_THROW_UNLESS(bytes.size() == 4 * values.size(), "LeBytesToFloats expects ",
                    4 * values.size(), " bytes for ", values.size(), " floats, got ", bytes.size());
  if constexpr (std::endian::native == std::endian::little) {
    if (!values.empty()) std::memcpy(values.data(), bytes.data(), bytes.size());
  } else {
    for (size_t i = 0; i < values.size(); ++i) {
      uint32_t word = 0;
      for (int b = 0; b < 4; ++b) word |= static_cast<uint32_t>(bytes[4 * i + b]) << (8 * b);
      values[i] = std::bit_cast<float>(word);
    }
  }
}

}  // namespace cher::nn
