#include "inspect/log_summary.h"

#include <algorithm>
#include <cstdio>
#include <set>
#include <sstream>

#include "common/transport/codec.h"
#include "common/transport/wire_types.h"

namespace cher::inspect {
namespace t = cher::transport;

namespace {

// open gaps remembered per stream (a gap older than this is counted, never filled)
constexpr size_t kMaxOpenGaps = 1 << 16;

struct StreamState {
  size_t index = 0;  // into LogSummary::streams
  int64_t next_seq = 0;
  std::set<int64_t> missing;
};

void AddUnique(std::vector<int64_t>* list, int64_t value) {
  if (value != 0 && std::find(list->begin(), list->end(), value) == list->end()) {
    list->push_back(value);
  }
}

// learner incarnation of a decoded learner message, 0 for others
template <typename Plain>
int64_t LearnerIncarnation(const Plain& message) {
  if constexpr (std::is_same_v<Plain, Heartbeat>) {
    return message.role == "learner" ? message.incarnation : 0;
  } else if constexpr (std::is_same_v<Plain, Metrics> || std::is_same_v<Plain, IngestRecord> ||
                       std::is_same_v<Plain, ConfigMessage>) {
    return message.learner_incarnation;
  } else {
    return 0;
  }
}

class Summarizer {
 public:
  explicit Summarizer(LogSummary* out) : out_(out) {}

  void Add(const transport::LogEvent& event) {
    ChannelSummary& channel = out_->channels[event.channel];
    if (channel.messages == 0) channel.first_utime = event.timestamp;
    ++channel.messages;
    channel.bytes += static_cast<int64_t>(event.data.size());
    channel.last_utime = event.timestamp;
    if (out_->events == 0) out_->first_utime = event.timestamp;
    ++out_->events;
    out_->last_utime = event.timestamp;
    if (const auto parts = transport::SplitChannel(event.channel)) {
      if (std::find(out_->runs.begin(), out_->runs.end(), parts->first) == out_->runs.end()) {
        out_->runs.push_back(parts->first);
      }
    }
    const transport::WireType* type = transport::TypeByChannel(event.channel);
    if (type == nullptr)
      type = transport::TypeByFingerprint(event.data);  // a cher type on another channel
    if (type == nullptr) return;
    channel.type = type->lcm_name;
    const std::string stream = type->stream;
    if (stream == "TRANSITIONS") {
      Decode<TransitionChunk>(event, &channel, [&](const TransitionChunk& c) { Chunk(c); });
    } else if (stream == "WEIGHTS") {
      Decode<WeightsFragment>(event, &channel, [](const auto&) {});
    } else if (stream == "EPISODES") {
      Decode<EpisodeSummary>(event, &channel, [](const auto&) {});
    } else if (stream == "METRICS") {
      Decode<Metrics>(event, &channel, [](const auto&) {});
    } else if (stream == "HEARTBEAT") {
      Decode<Heartbeat>(event, &channel, [](const auto&) {});
    } else if (stream == "CONTROL") {
      Decode<Control>(event, &channel, [](const auto&) {});
    } else if (stream == "INGEST") {
      Decode<IngestRecord>(event, &channel, [](const auto&) {});
    } else {
      Decode<ConfigMessage>(event, &channel, [](const auto&) {});
    }
  }

  void Finish() {
    for (auto& [key, state] : states_) out_->streams[state.index].gaps = state.missing.size();
  }

 private:
  template <typename Plain, typename Use>
  void Decode(const transport::LogEvent& event, ChannelSummary* channel, Use use) {
    // an observer accepts every run and any dimensions, but nothing unsafe
    t::Decoded<Plain> decoded = t::Decode<Plain>(event.data, t::Expectations{});
    if (!decoded.ok()) {
      const t::DecodeError& error = decoded.error();
      if (error.reason == t::RejectReason::kFingerprint) {
        ++channel->fingerprint_mismatch;
      } else {
        ++channel->rejected[std::string(t::RejectReasonName(error.reason))];
      }
      if (channel->first_rejection.empty()) channel->first_rejection = error.message;
      return;
    }
    AddUnique(&out_->learner_incarnations, LearnerIncarnation(decoded.value()));
    use(decoded.value());
  }

  void Chunk(const TransitionChunk& c) {
    const std::pair<int32_t, int64_t> key{c.actor_id, c.actor_incarnation};
    auto found = states_.find(key);
    if (found == states_.end()) {
      if (incarnations_[c.actor_id]++ > 0) ++out_->restarts[c.actor_id];
      out_->restarts.try_emplace(c.actor_id, 0);
      ChunkStream stream;
      stream.actor_id = c.actor_id;
      stream.incarnation = c.actor_incarnation;
      stream.first_seq = c.seq;
      out_->streams.push_back(stream);
      found = states_.emplace(key, StreamState{out_->streams.size() - 1, 0, {}}).first;
    }
    StreamState& state = found->second;
    ChunkStream& stream = out_->streams[state.index];
    if (c.seq < state.next_seq) {
      if (state.missing.erase(c.seq) == 0) {
        ++stream.duplicates;
        return;
      }
      ++stream.reordered;
    } else {
      for (int64_t gap = state.next_seq; gap < c.seq; ++gap) state.missing.insert(gap);
      while (state.missing.size() > kMaxOpenGaps) {
        state.missing.erase(state.missing.begin());
        ++stream.gaps;  // never filled now: counted at once
      }
      state.next_seq = c.seq + 1;
      stream.last_seq = c.seq;
    }
    ++stream.chunks;
    stream.steps += c.num_steps;
  }

  LogSummary* out_;
  std::map<std::pair<int32_t, int64_t>, StreamState> states_;
  std::map<int32_t, int64_t> incarnations_;
};

double RatePerS(int64_t messages, int64_t first_utime, int64_t last_utime) {
  const double span_s = static_cast<double>(last_utime - first_utime) * 1e-6;
  return span_s > 0 ? static_cast<double>(messages - 1) / span_s : 0.0;
}

}  // namespace

LogSummary SummarizeLog(const std::string& path) {
  LogSummary summary;
  summary.path = path;
  transport::LogReader reader(path);
  summary.file_bytes = reader.file_bytes();
  Summarizer summarizer(&summary);
  while (const auto event = reader.Next()) summarizer.Add(*event);
  summarizer.Finish();
  summary.damage = reader.damage();
  summary.sealed_events = reader.sealed_events();
  summary.unsealed_events = reader.unsealed_events();
  return summary;
}

nlohmann::json ToJson(const LogSummary& s) {
  nlohmann::json out;
  out["path"] = s.path;
  out["file_bytes"] = s.file_bytes;
  out["events"] = s.events;
  out["first_utime"] = s.first_utime;
  out["last_utime"] = s.last_utime;
  out["duration_s"] = static_cast<double>(s.last_utime - s.first_utime) * 1e-6;
  out["complete"] = !s.damage.has_value();
  out["sealed_events"] = s.sealed_events;
  out["unsealed_events"] = s.unsealed_events;
  if (s.damage) {
    out["stopped"] = {{"offset", s.damage->offset},
                      {"events_read", s.damage->events_read},
                      {"reason", s.damage->reason}};
  }
  out["runs"] = s.runs;
  out["learner_incarnations"] = s.learner_incarnations;
  nlohmann::json channels = nlohmann::json::object();
  for (const auto& [name, c] : s.channels) {
    channels[name] = {{"type", c.type},
                      {"messages", c.messages},
                      {"bytes", c.bytes},
                      {"first_utime", c.first_utime},
                      {"last_utime", c.last_utime},
                      {"rate_per_s", RatePerS(c.messages, c.first_utime, c.last_utime)},
                      {"fingerprint_mismatch", c.fingerprint_mismatch},
                      {"rejected", c.rejected}};
    if (!c.first_rejection.empty()) channels[name]["first_rejection"] = c.first_rejection;
  }
  out["channels"] = channels;
  nlohmann::json streams = nlohmann::json::array();
  for (const ChunkStream& c : s.streams) {
    streams.push_back({{"actor", c.actor_id},
                       {"incarnation", c.incarnation},
                       {"chunks", c.chunks},
                       {"steps", c.steps},
                       {"gaps", c.gaps},
                       {"duplicates", c.duplicates},
                       {"reordered", c.reordered},
                       {"first_seq", c.first_seq},
                       {"last_seq", c.last_seq}});
  }
  out["actor_streams"] = streams;
  nlohmann::json restarts = nlohmann::json::object();
  for (const auto& [actor, count] : s.restarts) restarts[std::to_string(actor)] = count;
  out["restarts"] = restarts;
  return out;
}

std::string DescribeLogStop(const transport::LogDamage& damage, const std::string& what) {
  std::ostringstream out;
  if (damage.torn_tail()) {
    out << "the log is cut at byte " << damage.offset << ", after " << damage.events_read
        << " events (a write cut short: its writer is still writing, or was killed); " << what
        << " stops there";
  } else {
    out << "the log is damaged at byte " << damage.offset << ", after " << damage.events_read
        << " events: " << damage.reason << "; " << what << " covers only the events before it";
  }
  return out.str();
}

std::string ToText(const LogSummary& s) {
  std::ostringstream out;
  char line[512];
  std::snprintf(line, sizeof line, "%s: %lld events, %lld bytes, %.3f s\n", s.path.c_str(),
                static_cast<long long>(s.events), static_cast<long long>(s.file_bytes),
                static_cast<double>(s.last_utime - s.first_utime) * 1e-6);
  out << line;
  if (s.sealed_events > 0) {
    out << "seals: " << s.sealed_events << " events verified";
    if (s.unsealed_events > 0) out << ", " << s.unsealed_events << " written before seals";
    out << "\n";
  }
  if (s.damage) {
    out << "STOPPED at byte " << s.damage->offset << " after " << s.damage->events_read
        << " events: " << s.damage->reason << "\n";
  }
  std::snprintf(line, sizeof line, "%-44s %-28s %9s %9s %11s %s\n", "channel", "type", "messages",
                "rate/s", "bytes", "problems");
  out << line;
  for (const auto& [name, c] : s.channels) {
    std::string problems;
    if (c.fingerprint_mismatch > 0) {
      problems += std::to_string(c.fingerprint_mismatch) + " of another type version; ";
    }
    for (const auto& [reason, count] : c.rejected) {
      problems += std::to_string(count) + " rejected (" + reason + "); ";
    }
    std::snprintf(line, sizeof line, "%-44s %-28s %9lld %9.2f %11lld %s\n", name.c_str(),
                  c.type.empty() ? "(not a cher type)" : c.type.c_str(),
                  static_cast<long long>(c.messages),
                  RatePerS(c.messages, c.first_utime, c.last_utime),
                  static_cast<long long>(c.bytes), problems.c_str());
    out << line;
  }
  if (!s.streams.empty()) {
    std::snprintf(line, sizeof line, "%6s %20s %8s %9s %6s %10s %9s %8s\n", "actor", "incarnation",
                  "chunks", "steps", "gaps", "duplicates", "reordered", "last_seq");
    out << "\n" << line;
    for (const ChunkStream& c : s.streams) {
      std::snprintf(line, sizeof line, "%6d %20lld %8lld %9lld %6lld %10lld %9lld %8lld\n",
                    c.actor_id, static_cast<long long>(c.incarnation),
                    static_cast<long long>(c.chunks), static_cast<long long>(c.steps),
                    static_cast<long long>(c.gaps), static_cast<long long>(c.duplicates),
                    static_cast<long long>(c.reordered), static_cast<long long>(c.last_seq));
      out << line;
    }
    for (const auto& [actor, count] : s.restarts) {
      if (count > 0) out << "actor " << actor << " restarted " << count << " time(s)\n";
    }
  }
  return out.str();
}

}  // namespace cher::inspect
