#include "learner/run_files.h"

#include <fcntl.h>
#include <lcm/eventlog.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "common/transport/event_log.h"
#include "common/util/check.h"
#include "common/util/checked_file.h"

namespace cher::learner {
namespace fs = std::filesystem;
namespace {

std::string JoinCsv(const std::vector<std::string>& values) {
  std::string line;
  for (size_t i = 0; i < values.size(); ++i) {
    if (i) line += ',';
    line += values[i];
  }
  return line;
}

}  // namespace

CsvTable::CsvTable(const std::string& path, std::vector<std::string> columns)
    : path_(path), columns_(std::move(columns)) {
  const std::string header = JoinCsv(columns_);
  bool exists = false;
  {
    std::ifstream in(path);
    std::string first;
    if (in.good() && std::getline(in, first)) {
      exists = true;
      CHER_THROW_UNLESS(first == header, path, " has header '", first, "', expected '", header,
                        "'");
    }
  }
  file_ = std::fopen(path.c_str(), "a");
  CHER_THROW_UNLESS(file_ != nullptr, "cannot open ", path, ": ", std::strerror(errno));
  if (!exists) {
    std::fprintf(file_, "%s\n", header.c_str());
    std::fflush(file_);
  }
}

CsvTable::~CsvTable() {
  if (file_) std::fclose(file_);
}

void CsvTable::Row(const std::vector<std::string>& values) {
  CHER_THROW_UNLESS(values.size() == columns_.size(), path_, ": row has ", values.size(),
                    " values, the header ", columns_.size());
  std::fprintf(file_, "%s\n", JoinCsv(values).c_str());
}

void CsvTable::Flush() {
  if (std::fflush(file_) != 0) ThrowIoError("cannot write " + path_);
}

int64_t CsvTable::Supersede(const std::string& column, int64_t limit,
                            const std::string& superseded_path) {
  const auto at = std::find(columns_.begin(), columns_.end(), column);
  CHER_THROW_UNLESS(at != columns_.end(), path_, " has no column '", column, "'");
  const size_t index = static_cast<size_t>(at - columns_.begin());
  Flush();
  std::ifstream in(path_);
  std::string line, kept, moved;
  std::getline(in, line);  // the header, checked when the table was opened
  kept = line + "\n";
  int64_t count = 0;
  while (std::getline(in, line)) {
    size_t start = 0;
    for (size_t i = 0; i < index && start != std::string::npos; ++i) {
      start = line.find(',', start);
      if (start != std::string::npos) ++start;
    }
    // a row cut short by a kill has no value there: it is superseded too
    const bool whole = start != std::string::npos && std::count(line.begin(), line.end(), ',') ==
                                                         static_cast<long>(columns_.size() - 1);
    long long value = 0;
    const bool parsed = whole && std::sscanf(line.c_str() + start, "%lld", &value) == 1;
    if (parsed && value <= limit) {
      kept += line + "\n";
    } else {
      moved += line + "\n";
      ++count;
    }
  }
  if (count == 0) return 0;
  // A kill between this append and the rewrite below leaves the rows in both files, and the
  // next incarnation supersedes the same block again: it is appended only if it is not already
  // the side file's tail, so a row is never kept twice.
  const bool exists = fs::exists(superseded_path);
  const std::string side = exists ? ReadWholeFile(superseded_path) : std::string();
  const bool already = side.size() >= moved.size() &&
                       side.compare(side.size() - moved.size(), moved.size(), moved) == 0;
  if (!already) {
    std::ofstream out(superseded_path, std::ios::app);
    if (!exists) out << JoinCsv(columns_) << "\n";
    out << moved;
    out.flush();
    CHER_THROW_UNLESS(out.good(), "cannot write ", superseded_path, ": ", std::strerror(errno));
  }
  std::fclose(file_);
  file_ = nullptr;
  WriteFileAtomically(path_, kept);
  file_ = std::fopen(path_.c_str(), "a");
  CHER_THROW_UNLESS(file_ != nullptr, "cannot open ", path_, ": ", std::strerror(errno));
  return count;
}

std::vector<std::string> EpisodeColumns(const envs::EnvSpec& task) {
  std::vector<std::string> columns = {"actor",  "incarnation", "steps",
                                      "return", "length",      "success"};
  for (const auto& name : task.info_names) {
    if (name != "success") columns.push_back(name);
  }
  return columns;
}

std::vector<std::string> EvalColumns(const envs::EnvSpec& task) {
  std::vector<std::string> columns = {"steps", "weights_version", "episodes"};
  if (task.has_success) columns.push_back("success_rate");
  columns.push_back("average_return");
  if (task.has_success) {
    for (size_t i = 0; i < task.eval_targets.size(); ++i) {
      columns.push_back("success_t" + std::to_string(i));
    }
  }
  for (const std::string& name : task.eval_extras) columns.push_back(name);
  return columns;
}

std::string Cell(double value) {
  if (!std::isfinite(value)) return std::isnan(value) ? "nan" : (value > 0 ? "inf" : "-inf");
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.8g", value);
  return buffer;
}

std::string Cell(int64_t value) { return std::to_string(value); }

Journal::Journal(const std::string& path) : path_(path) {
  std::error_code error;
  if (fs::exists(path, error) && fs::file_size(path, error) > 0) {
    transport::LogReader reader(path);
    while (reader.Next()) {
    }
    events_found_ = reader.events_read();
    if (const auto& damage = reader.damage()) {
      CHER_THROW_UNLESS(damage->torn_tail(), "journal ", path, " is damaged at byte ",
                        damage->offset, " of ", reader.file_bytes(), " (", damage->reason,
                        "), not at its tail; move it aside to continue the run without it");
      cut_bytes_ = reader.file_bytes() - reader.good_bytes();
      CHER_THROW_UNLESS(::truncate(path.c_str(), reader.good_bytes()) == 0, "cannot cut ", path,
                        " back to byte ", reader.good_bytes(), ": ", std::strerror(errno));
    }
  }
  log_ = lcm_eventlog_create(path.c_str(), "a");
  CHER_THROW_UNLESS(log_ != nullptr, "cannot open journal ", path, ": ", std::strerror(errno));
  events_ = events_found_;
  // LCM numbers the events it writes from its own counter, which starts at 0 for every handle:
  // a resumed journal numbers on, so each seal's number follows its event's
  log_->eventcount = eventnum_ = 2 * events_found_;
}

Journal::~Journal() {
  if (log_) lcm_eventlog_destroy(log_);
}

void Journal::Write(const std::string& channel, int64_t utime, std::span<const uint8_t> bytes) {
  const std::vector<uint8_t> seal = transport::SealFor(eventnum_, channel, utime, bytes);
  auto write = [&](const char* name, std::span<const uint8_t> data) {
    lcm_eventlog_event_t event{};
    CHER_DEMAND(log_->eventcount == eventnum_);  // the number the seal was computed with
    event.eventnum = eventnum_++;
    event.timestamp = utime;
    event.channellen = static_cast<int32_t>(std::strlen(name));
    event.datalen = static_cast<int32_t>(data.size());
    event.channel = const_cast<char*>(name);
    event.data = const_cast<uint8_t*>(data.data());
    if (lcm_eventlog_write_event(log_, &event) != 0) ThrowIoError("cannot write journal " + path_);
  };
  write(channel.c_str(), bytes);
  write(transport::kSealChannel, seal);
  ++events_;
}

void Journal::Flush() {
  if (std::fflush(log_->f) != 0) ThrowIoError("cannot write journal " + path_);
}

void WriteCheckpointKeepingPrevious(const CheckpointPaths& paths, std::string_view bytes) {
  const std::string incoming = paths.latest + ".new";
  WriteFileAtomically(incoming, bytes);
  // a kill between the two renames leaves previous (and the new file) but no latest: the
  // resume then falls back to previous
  if (fs::exists(paths.latest)) {
    if (::rename(paths.latest.c_str(), paths.previous.c_str()) != 0) {
      ThrowIoError("cannot rename " + paths.latest + " to " + paths.previous);
    }
  }
  if (::rename(incoming.c_str(), paths.latest.c_str()) != 0) {
    ThrowIoError("cannot rename " + incoming + " to " + paths.latest);
  }
}

}  // namespace cher::learner
