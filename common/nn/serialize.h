#pragma once
/// @file
/// Flat float vectors to and from little-endian IEEE-754 binary32 bytes, bit-exactly on any host:
/// the form of parameters in checkpoints and in the weights payload.

#include <cstdint>
#include <span>
#include <vector>

namespace cher::nn {

/// Appends the 4·values.size() little-endian bytes of `values` to `bytes`.
void AppendFloatsLe(std::span<const float> values, std::vector<uint8_t>* bytes);

/// The little-endian bytes of `values` (4 per value).
std::vector<uint8_t> FloatsToLeBytes(std::span<const float> values);

/// Decodes `bytes` into `values`, bit for bit (NaN payloads included).
/// @throws cher::Error unless bytes.size() == 4·values.size().
void LeBytesToFloats(std::span<const uint8_t> bytes, std::span<float> values);

}  // namespace cher::nn
