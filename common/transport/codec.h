#pragma once
/// @file
/// Conversion between the plain structs of messages.h and the generated LCM classes, encoding to
/// bytes, and the one safe way to decode received bytes: validate the raw encoding
/// (validation.h), run the generated decoder, convert, then check the decoded message.

#include <cstdint>
#include <span>
#include <vector>

#include "cher/lcmt_config.hpp"
#include "cher/lcmt_control.hpp"
#include "cher/lcmt_episode_summary.hpp"
#include "cher/lcmt_heartbeat.hpp"
#include "cher/lcmt_image_transition_chunk.hpp"
#include "cher/lcmt_ingest_record.hpp"
#include "cher/lcmt_metrics.hpp"
#include "cher/lcmt_transition_chunk.hpp"
#include "cher/lcmt_weights_fragment.hpp"
#include "common/messages/messages.h"
#include "common/transport/validation.h"

namespace cher::transport {

/// Maps each plain struct to its generated LCM class.
template <typename Plain>
struct LcmTypeOf;
template <>
struct LcmTypeOf<TransitionChunk> {
  using type = cher::lcmt_transition_chunk;
};
template <>
struct LcmTypeOf<WeightsFragment> {
  using type = cher::lcmt_weights_fragment;
};
template <>
struct LcmTypeOf<EpisodeSummary> {
  using type = cher::lcmt_episode_summary;
};
template <>
struct LcmTypeOf<Metrics> {
  using type = cher::lcmt_metrics;
};
template <>
struct LcmTypeOf<Heartbeat> {
  using type = cher::lcmt_heartbeat;
};
template <>
struct LcmTypeOf<Control> {
  using type = cher::lcmt_control;
};
template <>
struct LcmTypeOf<IngestRecord> {
  using type = cher::lcmt_ingest_record;
};
template <>
struct LcmTypeOf<ConfigMessage> {
  using type = cher::lcmt_config;
};

/// The generated LCM class that mirrors `Plain`.
template <typename Plain>
using LcmType = typename LcmTypeOf<Plain>::type;

/// Converts a chunk to its LCM form. @throws cher::Error when an array's size disagrees with
/// num_steps and the dimensions, or a dimension is negative.
cher::lcmt_transition_chunk ToLcm(const TransitionChunk& msg);
/// Converts a chunk with frames (image_bytes > 0) to version 2, lcmt_image_transition_chunk.
/// @throws cher::Error as ToLcm, or when image_bytes is 0 or the frames' sizes disagree.
cher::lcmt_image_transition_chunk ToImageLcm(const TransitionChunk& msg);
/// Converts a weights fragment to its LCM form. @throws cher::Error when net_names and net_params
/// differ in length or the payload is over kMaxFragmentPayload.
cher::lcmt_weights_fragment ToLcm(const WeightsFragment& msg);
/// Converts an episode summary. @throws cher::Error when info_names and info differ in length.
cher::lcmt_episode_summary ToLcm(const EpisodeSummary& msg);
/// Converts metrics. @throws cher::Error when names and values differ in length.
cher::lcmt_metrics ToLcm(const Metrics& msg);
/// Converts a heartbeat.
cher::lcmt_heartbeat ToLcm(const Heartbeat& msg);
/// Converts a control message. @throws cher::Error when the per-actor arrays differ in length.
cher::lcmt_control ToLcm(const Control& msg);
/// Converts an ingest record. @throws cher::Error when the per-chunk arrays differ in length.
cher::lcmt_ingest_record ToLcm(const IngestRecord& msg);
/// Converts a config message.
cher::lcmt_config ToLcm(const ConfigMessage& msg);

/// Converts a decoded LCM chunk to the plain struct. @throws cher::Error when its arrays
/// disagree with its counts (never after a successful safe decode).
TransitionChunk FromLcm(const cher::lcmt_transition_chunk& msg);
/// Converts a decoded version-2 chunk (frames included) to the plain struct.
TransitionChunk FromLcm(const cher::lcmt_image_transition_chunk& msg);
/// Converts a decoded LCM weights fragment to the plain struct.
WeightsFragment FromLcm(const cher::lcmt_weights_fragment& msg);
/// Converts a decoded LCM episode summary (flags become bools) to the plain struct.
EpisodeSummary FromLcm(const cher::lcmt_episode_summary& msg);
/// Converts decoded LCM metrics to the plain struct.
Metrics FromLcm(const cher::lcmt_metrics& msg);
/// Converts a decoded LCM heartbeat to the plain struct.
Heartbeat FromLcm(const cher::lcmt_heartbeat& msg);
/// Converts a decoded LCM control message to the plain struct.
Control FromLcm(const cher::lcmt_control& msg);
/// Converts a decoded LCM ingest record to the plain struct.
IngestRecord FromLcm(const cher::lcmt_ingest_record& msg);
/// Converts a decoded LCM config message to the plain struct.
ConfigMessage FromLcm(const cher::lcmt_config& msg);

/// Encodes a plain message as LCM bytes (fingerprint first), ready to publish. A chunk with
/// frames is encoded as lcmt_image_transition_chunk, one without as lcmt_transition_chunk.
/// @throws cher::Error when the message is inconsistent (see ToLcm) or its strings hold a NUL.
template <typename Plain>
std::vector<uint8_t> Encode(const Plain& msg);

/// Safely decodes received bytes into `Plain`: ValidateWire, then the generated decoder, then
/// FromLcm and CheckMessage. Never throws on any input and never allocates more than a small
/// multiple of the input size; a rejection says what was expected and what came. A chunk is
/// decoded from either version (by its fingerprint).
template <typename Plain>
Decoded<Plain> Decode(std::span<const uint8_t> bytes, const Expectations& expect);
template <>
std::vector<uint8_t> Encode(const TransitionChunk& msg);
template <>
Decoded<TransitionChunk> Decode(std::span<const uint8_t> bytes, const Expectations& expect);

}  // namespace cher::transport
