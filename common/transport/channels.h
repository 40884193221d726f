#pragma once
/// @file
/// LCM channel names of a run: `CHER/<run_id>/<STREAM>`, within LCM's 63-character limit.

#include <cstddef>
#include <string>
#include <string_view>

namespace cher::transport {

/// The streams every run publishes (DESIGN.md §2).
enum class Stream {
  kTransitions,  ///< actors -> learner: transition chunks
  kWeights,      ///< learner -> actors: weights fragments
  kEpisodes,     ///< actors -> observers: episode summaries
  kMetrics,      ///< learner -> observers: training metrics
  kHeartbeat,    ///< everyone -> everyone: liveness
  kControl,      ///< learner -> actors: credit and lifecycle
  kIngest,       ///< learner -> observers: which chunks were ingested before each update
  kConfig,       ///< learner -> everyone: the resolved configuration
  kEvalWeights,  ///< learner -> eval actor: the policy owed an evaluation on the run's grid
};

/// LCM's longest channel name, in characters.
inline constexpr size_t kMaxChannelLength = 63;

/// The channel suffix of `stream`: "TRANSITIONS", "WEIGHTS", "EPISODES", "METRICS",
/// "HEARTBEAT", "CONTROL", "INGEST", "CONFIG" or "EVAL_WEIGHTS".
std::string_view StreamName(Stream stream);

/// Throws unless `run_id` can name channels: non-empty, only letters, digits, '-', '_' and '.',
/// and short enough that every stream's channel fits kMaxChannelLength.
/// @throws cher::Error saying which character or length is wrong.
void CheckRunId(std::string_view run_id);

/// `CHER/<run_id>/<STREAM>`. @throws cher::Error when CheckRunId fails.
std::string ChannelName(std::string_view run_id, Stream stream);

/// A subscription pattern (LCM regex) matching every stream of `run_id` and no other run.
/// @throws cher::Error when CheckRunId fails.
std::string RunChannelPattern(std::string_view run_id);

}  // namespace cher::transport
