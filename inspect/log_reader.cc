#include "inspect/log_reader.h"

#include <lcm/eventlog.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "common/util/check.h"

namespace cher::inspect {
namespace {

constexpr uint32_t kSyncWord = 0xEDA1DA01u;
// sync word, event number, timestamp, channel length, data length
constexpr int64_t kHeaderBytes = 4 + 8 + 8 + 4 + 4;
// LCM's own reader refuses (or asserts on) longer channel names
constexpr int64_t kMaxChannelBytes = 999;

uint64_t BigEndian(const uint8_t* p, int bytes) {
  uint64_t value = 0;
  for (int i = 0; i < bytes; ++i) value = (value << 8) | p[i];
  return value;
}

}  // namespace

LogReader::LogReader(const std::string& path) : path_(path) {
  std::error_code error;
  file_bytes_ = static_cast<int64_t>(std::filesystem::file_size(path, error));
  CHER_THROW_UNLESS(!error, "cannot read log ", path, ": ", error.message());
  log_ = lcm_eventlog_create(path.c_str(), "r");
  CHER_THROW_UNLESS(log_ != nullptr, "cannot open log ", path, ": ", std::strerror(errno));
}

LogReader::~LogReader() {
  if (log_) lcm_eventlog_destroy(log_);
}

std::optional<LogEvent> LogReader::Stop(int64_t offset, std::string reason) {
  ended_ = true;
  damage_ = LogDamage{offset, events_read_, std::move(reason)};
  return std::nullopt;
}

std::optional<LogEvent> LogReader::Next() {
  if (ended_) return std::nullopt;
  const int64_t offset = ftello(log_->f);
  const int64_t remaining = file_bytes_ - offset;
  if (remaining == 0) {
    ended_ = true;
    return std::nullopt;
  }
  // check the header before LCM trusts it
  uint8_t header[kHeaderBytes];
  const size_t got = std::fread(header, 1, sizeof header, log_->f);
  if (static_cast<int64_t>(got) < kHeaderBytes) {
    return Stop(offset, "truncated: an event header needs " + std::to_string(kHeaderBytes) +
                            " bytes, only " + std::to_string(got) + " remain");
  }
  const uint32_t sync = static_cast<uint32_t>(BigEndian(header, 4));
  if (sync != kSyncWord) {
    char text[96];
    std::snprintf(text, sizeof text,
                  "corrupted: expected the event sync word 0xEDA1DA01, found 0x%08X", sync);
    return Stop(offset, text);
  }
  const int64_t channel_bytes = static_cast<int32_t>(BigEndian(header + 20, 4));
  const int64_t data_bytes = static_cast<int32_t>(BigEndian(header + 24, 4));
  if (channel_bytes <= 0 || channel_bytes > kMaxChannelBytes) {
    return Stop(offset, "corrupted: channel length " + std::to_string(channel_bytes) +
                            ", expected 1.." + std::to_string(kMaxChannelBytes));
  }
  if (data_bytes < 0) {
    return Stop(offset, "corrupted: data length " + std::to_string(data_bytes) + " is negative");
  }
  const int64_t body = remaining - kHeaderBytes;
  if (channel_bytes + data_bytes > body) {
    return Stop(offset, "truncated: the event needs " + std::to_string(channel_bytes + data_bytes) +
                            " bytes after its header, only " + std::to_string(body) + " remain");
  }
  // the header is sound: let LCM read the event from its start
  CHER_THROW_UNLESS(fseeko(log_->f, offset, SEEK_SET) == 0, "cannot seek in ", path_);
  LogEvent out;
  out.offset = offset;
  lcm_eventlog_event_t* event = lcm_eventlog_read_next_event(log_);
  if (event != nullptr) {
    out.eventnum = event->eventnum;
    out.timestamp = event->timestamp;
    out.channel.assign(event->channel, static_cast<size_t>(event->channellen));
    const auto* data = static_cast<const uint8_t*>(event->data);
    out.data.assign(data, data + event->datalen);
    lcm_eventlog_free_event(event);
  } else {
    // LCM 1.3.1 also checks the header of the event after this one and refuses this sound
    // event when that one is damaged ("Invalid header after log data"); this event's extent
    // is known, so read it here, and the next call stops at the damage
    out.eventnum = static_cast<int64_t>(BigEndian(header + 4, 8));
    out.timestamp = static_cast<int64_t>(BigEndian(header + 12, 8));
    out.channel.resize(static_cast<size_t>(channel_bytes));
    out.data.resize(static_cast<size_t>(data_bytes));
    const bool read =
        fseeko(log_->f, offset + kHeaderBytes, SEEK_SET) == 0 &&
        std::fread(out.channel.data(), 1, out.channel.size(), log_->f) == out.channel.size() &&
        std::fread(out.data.data(), 1, out.data.size(), log_->f) == out.data.size();
    if (!read)
      return Stop(offset, "the event could not be read: " + std::string(std::strerror(errno)));
  }
  // LCM reads ahead on its own; the next event starts right after this one
  CHER_THROW_UNLESS(
      fseeko(log_->f, offset + kHeaderBytes + channel_bytes + data_bytes, SEEK_SET) == 0,
      "cannot seek in ", path_);
  ++events_read_;
  return out;
}

}  // namespace cher::inspect
