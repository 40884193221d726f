#pragma once
/// @file
/// The learner's files in a run directory (DESIGN.md §5): CSV tables appended row by row, the
/// LCM-eventlog journal, and atomic checkpoint writes.

#include <cstdint>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

#include "common/envs/env.h"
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
/// config, every chunk it ingested, and the ingest records, in order.
class Journal {
 public:
  /// Opens `path` for appending. @throws cher::Error when LCM cannot open it.
  explicit Journal(const std::string& path);
  ~Journal();
  Journal(const Journal&) = delete;
  Journal& operator=(const Journal&) = delete;

  /// Appends one event. @throws cher::Error when writing fails.
  void Write(const std::string& channel, int64_t utime, std::span<const uint8_t> bytes);
  void Flush();
  int64_t events() const { return events_; }

 private:
  _lcm_eventlog_t* log_ = nullptr;
  int64_t events_ = 0;
};

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, fsync, rename.
void WriteFileAtomically(const std::string& path, const std::string& bytes);

}  // namespace cher::learner
