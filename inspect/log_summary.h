#pragma once
/// @file
/// `cher-inspect log`: what an LCM log (lcm-logger's bus log or a learner's journal.lcm) holds —
/// channels, counts, rates, times, per-actor chunk streams with their gaps and restarts, messages
/// of other type versions per channel, and where a damaged log stopped.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/transport/event_log.h"

namespace cher::inspect {

/// One channel of a log.
struct ChannelSummary {
  std::string type;  ///< the cher type it carries, "" for a foreign channel
  int64_t messages = 0;
  int64_t bytes = 0;
  int64_t first_utime = 0;  ///< log timestamps, microseconds since the Unix epoch
  int64_t last_utime = 0;
  /// Messages whose fingerprint is not this channel's type (another version of the types).
  int64_t fingerprint_mismatch = 0;
  /// Other rejections of the safe decoder, by reason name.
  std::map<std::string, int64_t> rejected;
  /// The first rejection's message, for the report.
  std::string first_rejection;
};

/// One (actor, incarnation) chunk stream on TRANSITIONS.
struct ChunkStream {
  int32_t actor_id = 0;
  int64_t incarnation = 0;
  int64_t chunks = 0;      ///< distinct chunks heard
  int64_t steps = 0;       ///< steps in them
  int64_t gaps = 0;        ///< sequence numbers skipped and never heard later
  int64_t duplicates = 0;  ///< chunks whose seq was already heard
  int64_t reordered = 0;   ///< chunks that arrived after a later seq (filling a gap)
  int64_t first_seq = -1, last_seq = -1;
};

/// Everything `cher-inspect log` reports.
struct LogSummary {
  std::string path;
  int64_t file_bytes = 0;
  int64_t events = 0;
  int64_t first_utime = 0, last_utime = 0;
  std::optional<transport::LogDamage> damage;  ///< set when the log could not be read to its end
  /// Events whose journal seal was verified, and events read without one (a bus log, a journal
  /// written before seals).
  int64_t sealed_events = 0, unsealed_events = 0;
  std::map<std::string, ChannelSummary> channels;
  std::vector<ChunkStream> streams;  ///< in order of first appearance
  /// Per actor: incarnations after the first one (restarts), in order of appearance.
  std::map<int32_t, int64_t> restarts;
  std::vector<int64_t> learner_incarnations;  ///< from CONFIG, INGEST, METRICS, HEARTBEAT
  std::vector<std::string> runs;              ///< run ids in channel names
};

/// Reads the whole log at `path` (up to any damage). @throws cher::Error when it cannot be opened.
LogSummary SummarizeLog(const std::string& path);

/// The summary for machines.
nlohmann::json ToJson(const LogSummary& summary);

/// The summary for people.
std::string ToText(const LogSummary& summary);

/// One sentence on where a log stopped being read and what `what` ("the summary", "the export")
/// covers: for a torn tail, that the log is cut at byte X (a write cut short: its writer still
/// writes, or was killed) and `what` stops there; for damage inside the log (a seal that does not
/// match, a header that cannot be an event's), that it is damaged at byte X, why, and that `what`
/// covers only the events before it.
std::string DescribeLogStop(const transport::LogDamage& damage, const std::string& what);

}  // namespace cher::inspect
