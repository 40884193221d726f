#pragma once
/// @file
/// Random valid messages of every type, for the transport tests.

#include <string>

#include "common/messages/messages.h"
#include "common/transport/validation.h"
#include "common/util/rng.h"

namespace cher::transport::testing {

/// The run every sample message belongs to.
inline const std::string kRunId = "point-maze-cher-s1-a1b2c3";

/// Chunk dimensions used unless a test says otherwise.
inline constexpr ExpectedDims kDims{7, 3, 2, 4};

/// What receivers in the tests expect: kRunId and kDims.
Expectations TestExpectations();

/// A random valid chunk of 1..max_steps steps with the given dimensions.
TransitionChunk RandomChunk(Rng& rng, const ExpectedDims& dims, int max_steps = 12);
/// A random valid weights fragment (its payload is random; it belongs to no real version).
WeightsFragment RandomFragment(Rng& rng);
/// A random valid episode summary.
EpisodeSummary RandomEpisode(Rng& rng);
/// Random valid metrics.
Metrics RandomMetrics(Rng& rng);
/// A random valid heartbeat.
Heartbeat RandomHeartbeat(Rng& rng);
/// A random valid control message.
Control RandomControl(Rng& rng);
/// A random valid ingest record.
IngestRecord RandomIngest(Rng& rng);
/// A random valid config message.
ConfigMessage RandomConfig(Rng& rng);

/// A random valid message of type `T`, for typed tests.
template <typename T>
T RandomMessage(Rng& rng);

}  // namespace cher::transport::testing
