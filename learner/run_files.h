#pragma once
/// @file
/// The learner's files in a run directory (DESIGN.md §5): the CSV tables' columns (the tables
/// themselves are common/util/csv.h's), the LCM-eventlog journal, and atomic checkpoint writes.

#include <cstdint>
#include <cstdio>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/envs/env.h"
#include "common/rl/checkpoint_file.h"
#include "common/util/atomic_file.h"
#include "common/util/csv.h"
#include "common/util/process.h"

struct _lcm_eventlog_t;

namespace cher::learner {

using cher::Cell;
using cher::NowUtime;
using cher::ResidentMb;

/// episodes.csv's columns: the episode's actor, incarnation, step, return, length and success,
/// then the task's other info values.
std::vector<std::string> EpisodeColumns(const envs::EnvSpec& task);

/// eval.csv's columns: steps, weights_version, episodes, then a success rate (and one per
/// evaluation target) only where the task defines success, the average return, and the mean of
/// each of the task's eval_extras (mean speed, its spread and safety interventions on the
/// traffic tasks; apples and bombs on Ant Gather).
std::vector<std::string> EvalColumns(const envs::EnvSpec& task);

/// The learner's journal: an LCM eventlog (readable by lcm-logplayer and LCM's log API) of the
/// config, every chunk it ingested, and the ingest records, in order, each followed by its seal
/// (transport/event_log.h).
class Journal {
 public:
  /// Opens `path` for appending. An existing journal is read through first: a tail cut short by
  /// a killed learner (a partial event, or an event without its seal) is cut away, so what is
  /// appended follows the last complete event.
  /// @throws cher::Error when LCM cannot open it, or when the journal is damaged before its tail
  /// (appending after damage would bury the rest of the run; the message says where).
  explicit Journal(const std::string& path);
  ~Journal();
  Journal(const Journal&) = delete;
  Journal& operator=(const Journal&) = delete;

  /// Appends one event and its seal. @throws cher::Error when writing fails.
  void Write(const std::string& channel, int64_t utime, std::span<const uint8_t> bytes);
  /// Hands what is buffered to the kernel. @throws cher::Error when that fails.
  void Flush();
  /// Flush, then waits until the kernel has it on disk: before a checkpoint, so that no
  /// checkpoint (itself synced) holds a state the journal cannot replay to, after a kill or a
  /// crash. @throws cher::Error when either fails.
  void Sync();
  int64_t events() const { return events_; }
  /// Bytes cut from a torn tail when the journal was opened (0 when it was whole), and the
  /// events found before it.
  int64_t cut_bytes() const { return cut_bytes_; }
  int64_t events_found() const { return events_found_; }

 private:
  std::string path_;
  _lcm_eventlog_t* log_ = nullptr;
  int64_t events_ = 0;  // events written, seals not counted
  int64_t eventnum_ = 0;
  int64_t cut_bytes_ = 0;
  int64_t events_found_ = 0;
};

using cher::WriteFileAtomically;

using rl::CheckpointPaths;

/// Writes a checkpoint's `bytes` as `paths.latest`, keeping the former latest as previous.
void WriteCheckpointKeepingPrevious(const CheckpointPaths& paths, std::string_view bytes);

}  // namespace cher::learner
