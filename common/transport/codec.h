#pragma once
/// @file
/// Encoding the plain structs of messages.h to LCM bytes, and the one safe way to decode received
/// bytes: validate the raw encoding (validation.h), decode it straight into the plain struct,
/// then check the decoded message. Both follow each message's description
/// (common/messages/message_fields.h); the bytes are those lcm-gen's coders read and write.

#include <cstdint>
#include <span>
#include <vector>

#include "common/messages/messages.h"
#include "common/transport/validation.h"

namespace cher::transport {

/// Encodes a plain message as LCM bytes (fingerprint first), ready to publish. A chunk with
/// frames is encoded as lcmt_image_transition_chunk, one without as lcmt_transition_chunk.
/// @throws cher::Error when an array's size disagrees with its counts (num_steps × obs_dim, one
/// per net name, ...), a count or dimension is negative, a payload is over kMaxFragmentPayload,
/// or a string holds a NUL.
template <typename Plain>
std::vector<uint8_t> Encode(const Plain& msg);

/// Safely decodes received bytes into `Plain`: ValidateWire, then the decoder, then CheckMessage.
/// Never throws on any input and never allocates more than a small multiple of the input size; a
/// rejection says what was expected and what came. A chunk is decoded from either version (by its
/// fingerprint).
template <typename Plain>
Decoded<Plain> Decode(std::span<const uint8_t> bytes, const Expectations& expect);

/// ValidateWire and the decoder without CheckMessage, for a receiver that checks the decoded
/// message itself against other expectations (the learner blames the actor a chunk names).
template <typename Plain>
Decoded<Plain> DecodeUnchecked(std::span<const uint8_t> bytes, const Expectations& expect);

}  // namespace cher::transport
