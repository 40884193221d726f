#pragma once
/// @file
/// The learner's files in a run directory (DESIGN.md §5): CSV tables appended row by row, the
/// LCM-eventlog journal, and atomic checkpoint writes.

#include <cstdint>
#include <cstdio>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/envs/env.h"
#include "common/rl/checkpoint_file.h"
#include "common/util/atomic_file.h"
#include "common/util/process.h"

struct _lcm_eventlog_t;

namespace cher::learner {

using cher::NowUtime;
using cher::ResidentMb;

/// An append-only CSV file with a fixed header; resuming a run appends to the existing file.
class CsvTable {
 public:
  /// Opens (or creates, writing `columns` as the header) the file at `path`.
  /// @throws cher::Error when the file cannot be opened, or an existing header differs.
  CsvTable(const std::string& path, std::vector<std::string> columns);
  ~CsvTable();
  CsvTable(const CsvTable&) = delete;
  CsvTable& operator=(const CsvTable&) = delete;

  /// Moves every row whose `column` exceeds `limit` out of the file (rewritten atomically) and
  /// appends them to `superseded_path` (same header), so the file holds only what a run resumed
  /// from a checkpoint at `limit` continues. @returns the rows moved.
  /// @throws cher::Error when a file cannot be read or written, or `column` is not a column.
  int64_t Supersede(const std::string& column, int64_t limit, const std::string& superseded_path);

  /// Appends one row; @pre values.size() == columns. Numbers are written plainly.
  void Row(const std::vector<std::string>& values);
  void Flush();
  const std::vector<std::string>& columns() const { return columns_; }

 private:
  std::string path_;
  std::vector<std::string> columns_;
  std::FILE* file_ = nullptr;
};

/// episodes.csv's columns: the episode's actor, incarnation, step, return, length and success,
/// then the task's other info values.
std::vector<std::string> EpisodeColumns(const envs::EnvSpec& task);

/// eval.csv's columns: steps, weights_version, episodes, then a success rate (and one per
/// evaluation target) only where the task defines success, the average return, and the mean of
/// each of the task's eval_extras (mean speed, its spread and safety interventions on the
/// traffic tasks; apples and bombs on Ant Gather).
std::vector<std::string> EvalColumns(const envs::EnvSpec& task);

/// A number as CSV text: integers plainly, others with up to 8 significant digits.
std::string Cell(double value);
std::string Cell(int64_t value);
inline std::string Cell(int value) { return Cell(static_cast<int64_t>(value)); }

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
