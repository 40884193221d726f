#include "learner/run_files.h"

#include <fcntl.h>
#include <lcm/eventlog.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "common/util/check.h"

namespace cher::learner {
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

void CsvTable::Flush() { std::fflush(file_); }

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

Journal::Journal(const std::string& path) {
  log_ = lcm_eventlog_create(path.c_str(), "a");
  CHER_THROW_UNLESS(log_ != nullptr, "cannot open journal ", path, ": ", std::strerror(errno));
}

Journal::~Journal() {
  if (log_) lcm_eventlog_destroy(log_);
}

void Journal::Write(const std::string& channel, int64_t utime, std::span<const uint8_t> bytes) {
  lcm_eventlog_event_t event{};
  event.eventnum = events_;
  event.timestamp = utime;
  event.channellen = static_cast<int32_t>(channel.size());
  event.datalen = static_cast<int32_t>(bytes.size());
  event.channel = const_cast<char*>(channel.c_str());
  event.data = const_cast<uint8_t*>(bytes.data());
  CHER_THROW_UNLESS(lcm_eventlog_write_event(log_, &event) == 0,
                    "journal write failed: ", std::strerror(errno));
  ++events_;
}

void Journal::Flush() { std::fflush(log_->f); }

void WriteFileAtomically(const std::string& path, const std::string& bytes) {
  const std::string temp = path + ".tmp";
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  CHER_THROW_UNLESS(fd >= 0, "cannot create ", temp, ": ", std::strerror(errno));
  size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      ::close(fd);
      CHER_THROW_UNLESS(false, "cannot write ", temp, ": ", std::strerror(errno));
    }
    written += static_cast<size_t>(n);
  }
  ::fsync(fd);
  ::close(fd);
  std::filesystem::rename(temp, path);
}

}  // namespace cher::learner
