#pragma once
/// @file
/// The learner's view of its actors: sequence tracking per (actor, incarnation) — gaps, late and
/// duplicate chunks, restarts — config checks, where each actor runs and when it was last heard,
/// and the rows of transport.csv.

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/config/run_config.h"
#include "common/messages/messages.h"
#include "common/util/process.h"
#include "learner/inbox.h"

namespace cher::learner {

/// What happens to an arriving chunk.
enum class ChunkVerdict {
  kIngest,     ///< next in its stream (or after a gap): ingest it
  kDuplicate,  ///< seen before: drop
  kLate,       ///< arrived after later chunks of its stream, or from a retired incarnation
  kRejected,   ///< its actor's config does not match the learner's
};

/// Per (actor, incarnation) counters.
struct ActorStats {
  int64_t chunks = 0;  ///< chunks ingested
  int64_t steps = 0;   ///< steps in them
  int64_t lost = 0;    ///< chunks never received (seq gaps not filled later)
  int64_t duplicates = 0;
  int64_t late = 0;
  int64_t rejected_config = 0;
  double staleness_sum = 0.0;  ///< Σ (newest published version − version that acted)
  int64_t staleness_count = 0;
  int64_t first_version = -1;  ///< weights version that acted in the first ingested chunk
  int64_t last_version = -1;   ///< ... and in the latest one
};

/// Tracks every actor the learner has heard.
class ActorTable {
 public:
  /// `config` is the learner's resolved config; `config_hash` its hash.
  ActorTable(const config::RunConfig& config, int64_t config_hash);

  /// For a resumed learner: each stream's loss accounting begins at the first chunk this learner
  /// hears from it, since the chunks an actor sent before were the previous incarnation's to
  /// receive (counted here they would be lost twice). The cost: a loss of that very first chunk
  /// goes uncounted.
  void JoinStreamsMidway() { join_midway_ = true; }

  /// Checks a heartbeat's environment, dimensions and config hash; registers the actor, the host
  /// the heartbeat names and `heard_utime` (this host's clock, µs since the Unix epoch) as when
  /// it was last heard. Returns the one log line for a newly rejected actor.
  ///
  /// Credit moves with chunks, so an actor whose every chunk of a credit window was lost would
  /// wait for credit forever. When its heartbeat says it acted past the last chunk heard and no
  /// chunk has come for kWindowLostAfterUs, what it sent since is taken as lost (the next chunk's
  /// sequence number counts it) and its credit restarts from the heartbeat's step counter. A
  /// learner that is merely behind is no reason to wait: heartbeats and chunks come through one
  /// first-in first-out inbox, so every chunk the actor sent before this heartbeat has been taken
  /// unless it was lost (before, a busy learner, whose inbox always held something, never gave a
  /// window up, and an actor behind a lossy link stopped for good).
  std::optional<std::string> OnHeartbeat(const Heartbeat& heartbeat,
                                         int64_t heard_utime = NowUtime());

  /// How long after its last chunk an actor that acted on is taken to have lost its window.
  static constexpr int64_t kWindowLostAfterUs = 5'000'000;

  /// Classifies a chunk (updating the counters) before it is ingested; whatever the verdict,
  /// its stream was heard at `heard_utime`. `newest_version` is the newest weights version
  /// published, for staleness. `log_line` receives a line for a newly rejected actor or a
  /// restart.
  ChunkVerdict OnChunk(const TransitionChunk& chunk, int64_t newest_version, std::string* log_line,
                       int64_t heard_utime = NowUtime());

  /// Current incarnations and ingested steps, for CONTROL: credit = the actor's step counter at
  /// its latest ingested chunk + window, or −1 for a rejected actor.
  void FillControl(int64_t credit_window, Control* control) const;

  /// Rows of transport.csv, with the inbox's rejections merged in (columns: see Columns()),
  /// written at `now_utime`. Each (actor, incarnation) row ends in the host its heartbeats name
  /// ("" before one) and when it was last heard (last_heard_s: seconds since the Unix epoch on
  /// this, the learner's, clock; "" for an actor only the inbox's rejections name); the
  /// `unattributed` row's are the learner's own host and `now_utime`, so a reader tells how long
  /// ago an actor was heard from the learner's clock alone (that row's time minus the actor's),
  /// plus the file's age.
  std::vector<std::vector<std::string>> Rows(const InboxCounters& inbox,
                                             int64_t now_utime = NowUtime()) const;
  static std::vector<std::string> Columns();

  /// When a training actor this learner takes was last heard (a chunk or a heartbeat; µs on this
  /// host's clock): the latest over them, 0 before any was.
  int64_t last_heard_utime() const;

  int64_t restarts() const { return restarts_; }
  int64_t total_lost() const;

 private:
  struct Stream {
    ActorStats stats;
    int64_t next_seq = 0;
    std::set<int64_t> missing;  // gaps that may still be filled by a late chunk
    bool rejected = false;
    // the actor's own step counter at the end of its latest ingested chunk (or, before any
    // chunk, in its latest heartbeat): credit is stated in that counter, so it survives a
    // learner resume
    int64_t acked_actor_steps = 0;
    bool acked_from_chunk = false;
    bool heard_chunk = false;
    std::string host;              // as its latest heartbeat names it
    int64_t last_heard_utime = 0;  // its latest chunk or heartbeat, on the learner's clock
    int64_t last_chunk_utime = 0;  // its latest ingested chunk, on the learner's clock
  };
  std::optional<std::string> CheckConfig(const std::string& env, int64_t hash, int obs, int context,
                                         int goal, int action) const;
  Stream& Register(int32_t actor_id, int64_t incarnation, std::string* log_line);

  const config::RunConfig& config_;
  int64_t config_hash_;
  std::string host_ = HostName();  // the learner's
  std::map<ActorKey, Stream> streams_;
  std::map<int32_t, int64_t> current_;  // actor id → its current incarnation
  int64_t restarts_ = 0;
  bool join_midway_ = false;
};

}  // namespace cher::learner
