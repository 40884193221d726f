#include "learner/actor_table.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "learner/run_files.h"

namespace cher::learner {

namespace t = cher::transport;

namespace {

// µs since the Unix epoch as seconds to the millisecond ("" for never)
std::string UnixSeconds(int64_t utime) {
  if (utime <= 0) return "";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%lld.%03lld", static_cast<long long>(utime / 1000000),
                static_cast<long long>(utime % 1000000 / 1000));
  return buffer;
}

}  // namespace

ActorTable::ActorTable(const config::RunConfig& config, int64_t config_hash)
    : config_(config), config_hash_(config_hash) {}

std::optional<std::string> ActorTable::CheckConfig(const std::string& env, int64_t hash, int obs,
                                                   int context, int goal, int action) const {
  const rl::TaskShape expected = config::TaskOf(config_).shape;
  std::ostringstream diff;
  if (env != config_.run.env) diff << " env '" << env << "' vs '" << config_.run.env << "'";
  if (obs != expected.obs_dim) diff << " obs_dim " << obs << " vs " << expected.obs_dim;
  if (context != expected.context_dim) {
    diff << " context_dim " << context << " vs " << expected.context_dim;
  }
  if (goal != expected.goal_dim) diff << " goal_dim " << goal << " vs " << expected.goal_dim;
  if (action != expected.action_dim) {
    diff << " action_dim " << action << " vs " << expected.action_dim;
  }
  if (hash != config_hash_) diff << " config_hash " << hash << " vs " << config_hash_;
  if (diff.str().empty()) return std::nullopt;
  return diff.str();
}

ActorTable::Stream& ActorTable::Register(int32_t actor_id, int64_t incarnation,
                                         std::string* log_line) {
  const ActorKey key{actor_id, incarnation};
  auto [it, inserted] = streams_.try_emplace(key);
  if (inserted) {
    auto current = current_.find(actor_id);
    if (current != current_.end() && current->second != incarnation) {
      ++restarts_;
      if (log_line) {
        *log_line = "actor " + std::to_string(actor_id) + " restarted: incarnation " +
                    std::to_string(current->second) + " -> " + std::to_string(incarnation);
      }
    }
    current_[actor_id] = incarnation;
  }
  return it->second;
}

std::optional<std::string> ActorTable::OnHeartbeat(const Heartbeat& hb, int64_t heard_utime) {
  if (hb.role != "actor" && hb.role != "eval") return std::nullopt;
  const auto mismatch = CheckConfig(hb.env_name, hb.config_hash, hb.obs_dim, hb.context_dim,
                                    hb.goal_dim, hb.action_dim);
  if (hb.role == "eval") {
    if (!mismatch) return std::nullopt;
    return "eval actor (incarnation " + std::to_string(hb.incarnation) +
           ") does not match this learner:" + *mismatch;
  }
  std::string restart;
  Stream& stream = Register(hb.actor_id, hb.incarnation, &restart);
  if (!hb.hostname.empty()) stream.host = hb.hostname;
  stream.last_heard_utime = std::max(stream.last_heard_utime, heard_utime);
  if (!stream.acked_from_chunk) stream.acked_actor_steps = hb.steps;
  // a window lost whole (OnHeartbeat's comment in actor_table.h)
  if (stream.acked_from_chunk && hb.steps > stream.acked_actor_steps &&
      heard_utime - stream.last_chunk_utime > kWindowLostAfterUs) {
    stream.acked_actor_steps = hb.steps;
  }
  if (mismatch && !stream.rejected) {
    stream.rejected = true;
    return "rejected actor " + std::to_string(hb.actor_id) + " (incarnation " +
           std::to_string(hb.incarnation) +
           "): its config does not match this learner's:" + *mismatch;
  }
  if (!restart.empty()) return restart;
  return std::nullopt;
}

int64_t ActorTable::last_heard_utime() const {
  int64_t last = 0;
  for (const auto& [key, stream] : streams_) {
    if (!stream.rejected) last = std::max(last, stream.last_heard_utime);
  }
  return last;
}

ChunkVerdict ActorTable::OnChunk(const TransitionChunk& c, int64_t newest_version,
                                 std::string* log_line, int64_t heard_utime) {
  const auto current = current_.find(c.actor_id);
  if (current != current_.end() && current->second != c.actor_incarnation &&
      streams_.count({c.actor_id, c.actor_incarnation}) > 0) {
    // a chunk of a retired incarnation, arriving after its successor announced itself
    Stream& retired = streams_[{c.actor_id, c.actor_incarnation}];
    ++retired.stats.late;
    retired.last_heard_utime = std::max(retired.last_heard_utime, heard_utime);
    return ChunkVerdict::kLate;
  }
  Stream& stream = Register(c.actor_id, c.actor_incarnation, log_line);
  stream.last_heard_utime = std::max(stream.last_heard_utime, heard_utime);
  if (!stream.rejected) {
    if (const auto mismatch = CheckConfig(c.env_name, c.config_hash, c.obs_dim, c.context_dim,
                                          c.goal_dim, c.action_dim)) {
      stream.rejected = true;
      *log_line = "rejected actor " + std::to_string(c.actor_id) + " (incarnation " +
                  std::to_string(c.actor_incarnation) +
                  "): its config does not match this learner's:" + *mismatch;
    }
  }
  if (stream.rejected) {
    ++stream.stats.rejected_config;
    return ChunkVerdict::kRejected;
  }
  ActorStats& s = stream.stats;
  if (join_midway_ && !stream.heard_chunk) stream.next_seq = c.seq;
  stream.heard_chunk = true;
  if (c.seq < stream.next_seq) {
    if (stream.missing.erase(c.seq) > 0) {
      ++s.late;  // fills a gap, but its period was already cut: not ingested
      --s.lost;
      return ChunkVerdict::kLate;
    }
    ++s.duplicates;
    return ChunkVerdict::kDuplicate;
  }
  for (int64_t gap = stream.next_seq; gap < c.seq; ++gap) {
    stream.missing.insert(gap);
    ++s.lost;
  }
  // only recent gaps can still be filled; forget old ones so memory stays bounded
  while (stream.missing.size() > 1024) stream.missing.erase(stream.missing.begin());
  stream.next_seq = c.seq + 1;
  ++s.chunks;
  s.steps += c.num_steps;
  stream.acked_actor_steps = c.actor_steps + c.num_steps;
  stream.acked_from_chunk = true;
  stream.last_chunk_utime = heard_utime;
  if (s.first_version < 0) s.first_version = c.weights_version;
  s.last_version = c.weights_version;
  if (c.weights_version >= 0 && newest_version >= c.weights_version) {
    s.staleness_sum += static_cast<double>(newest_version - c.weights_version);
    ++s.staleness_count;
  }
  return ChunkVerdict::kIngest;
}

void ActorTable::FillControl(int64_t credit_window, Control* control) const {
  control->actor_ids.clear();
  control->actor_incarnations.clear();
  control->actor_ingested_steps.clear();
  control->credit_steps.clear();
  for (const auto& [actor_id, incarnation] : current_) {
    const Stream& stream = streams_.at({actor_id, incarnation});
    control->actor_ids.push_back(actor_id);
    control->actor_incarnations.push_back(incarnation);
    control->actor_ingested_steps.push_back(stream.stats.steps);
    control->credit_steps.push_back(stream.rejected ? -1
                                                    : stream.acked_actor_steps + credit_window);
  }
}

std::vector<std::string> ActorTable::Columns() {
  std::vector<std::string> columns = {"actor", "incarnation", "chunks", "steps",
                                      "lost",  "duplicates",  "late",   "overflow"};
  for (int r = 0; r < t::kNumRejectReasons; ++r) {
    columns.push_back("rejected_" +
                      std::string(t::RejectReasonName(static_cast<t::RejectReason>(r))));
  }
  columns.push_back("rejected_config");
  columns.push_back("staleness");
  columns.push_back("first_version");
  columns.push_back("last_version");
  // where the actor runs and when the learner last heard it (Rows() says how)
  columns.push_back("host");
  columns.push_back("last_heard_s");
  return columns;
}

std::vector<std::vector<std::string>> ActorTable::Rows(const InboxCounters& inbox,
                                                       int64_t now_utime) const {
  std::vector<std::vector<std::string>> rows;
  auto reject_cells = [](const t::RejectCounts& counts, std::vector<std::string>* row) {
    for (int r = 0; r < t::kNumRejectReasons; ++r) {
      row->push_back(Cell(counts.count(static_cast<t::RejectReason>(r))));
    }
  };
  for (const auto& [key, stream] : streams_) {
    const ActorStats& s = stream.stats;
    std::vector<std::string> row = {Cell(int64_t{key.actor_id}),
                                    Cell(key.incarnation),
                                    Cell(s.chunks),
                                    Cell(s.steps),
                                    Cell(s.lost),
                                    Cell(s.duplicates),
                                    Cell(s.late),
                                    "0"};
    const auto found = inbox.by_actor.find(key);
    reject_cells(found == inbox.by_actor.end() ? t::RejectCounts{} : found->second, &row);
    row.push_back(Cell(s.rejected_config));
    row.push_back(Cell(s.staleness_count ? s.staleness_sum / s.staleness_count : 0.0));
    row.push_back(Cell(s.first_version));
    row.push_back(Cell(s.last_version));
    row.push_back(stream.host);
    row.push_back(UnixSeconds(stream.last_heard_utime));
    rows.push_back(row);
  }
  // rejections blamed on an (actor, incarnation) the learner never otherwise heard
  for (const auto& [key, counts] : inbox.by_actor) {
    if (streams_.count(key)) continue;
    std::vector<std::string> row = {
        Cell(int64_t{key.actor_id}), Cell(key.incarnation), "0", "0", "0", "0", "0", "0"};
    reject_cells(counts, &row);
    for (const char* cell : {"0", "0", "-1", "-1", "", ""}) row.push_back(cell);
    rows.push_back(row);
  }
  std::vector<std::string> row = {"unattributed",      "", "0", "0", "0", "0", "0",
                                  Cell(inbox.overflow)};
  reject_cells(inbox.unattributed, &row);
  for (const char* cell : {"0", "0", "-1", "-1"}) row.push_back(cell);
  row.push_back(host_);
  row.push_back(UnixSeconds(now_utime));
  rows.push_back(row);
  return rows;
}

int64_t ActorTable::total_lost() const {
  int64_t lost = 0;
  for (const auto& [key, stream] : streams_) lost += stream.stats.lost;
  return lost;
}

}  // namespace cher::learner
