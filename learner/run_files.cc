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

void Journal::Sync() {
  Flush();
  if (::fdatasync(::fileno(log_->f)) != 0) ThrowIoError("cannot sync journal " + path_);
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
