#pragma once
/// @file
/// What fits one Ethernet frame. A UDP datagram larger than a frame travels as IP fragments and
/// is lost whole when any one is lost, and the receiving kernel holds the fragments of an
/// incomplete datagram for net.ipv4.ipfrag_time in a bounded store, past which it drops them
/// all: on a LAN that loses frames, a message of one frame is the one that loses least.

#include <cstdint>
#include <string>

#include "common/messages/messages.h"

namespace cher::transport {

/// Bytes of one LCM datagram that still travels in a single 1500-byte Ethernet frame: the MTU
/// less the IPv4 (20) and UDP (8) headers.
inline constexpr int32_t kFrameDatagramBytes = 1472;

/// The bytes LCM 1.3.1 sends for a message of `encoded_bytes` on `channel` when it fits one
/// datagram: its 8-byte header, the channel name and its NUL, the message.
int64_t DatagramBytes(const std::string& channel, int64_t encoded_bytes);

/// Steps per transition chunk on a run of `url`: `chunk_steps` on a ttl=0 URL and for chunks
/// that carry frames; on ttl >= 1 the most steps, up to `chunk_steps` and at least 1, whose
/// chunk on `channel` is one datagram of one frame. `header` holds the chunk's dimensions and
/// info names (its steps do not matter).
int ChunkStepsForUrl(const TransitionChunk& header, int chunk_steps, const std::string& url,
                     const std::string& channel);

}  // namespace cher::transport
