#include "common/transport/event_log.h"

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "common/util/check.h"
#include "common/util/crc32c.h"

namespace cher::transport {
namespace {

constexpr uint32_t kSyncWord = 0xEDA1DA01u;
// sync word, event number, timestamp, channel length, data length
constexpr int64_t kHeaderBytes = 4 + 8 + 8 + 4 + 4;
// LCM's own reader refuses (or asserts on) longer channel names
constexpr int64_t kMaxChannelBytes = 999;
constexpr char kSealMagic[8] = {'C', 'H', 'E', 'R', 'S', 'E', 'A', 'L'};
constexpr size_t kSealBytes = sizeof kSealMagic + 4;

uint64_t BigEndian(const uint8_t* p, int bytes) {
  uint64_t value = 0;
  for (int i = 0; i < bytes; ++i) value = (value << 8) | p[i];
  return value;
}

void PutBigEndian(uint64_t value, int bytes, uint8_t* out) {
  for (int i = 0; i < bytes; ++i) out[i] = static_cast<uint8_t>(value >> (8 * (bytes - 1 - i)));
}

// over the event as the file holds it: its whole header, channel and data
uint32_t EventCrc(int64_t eventnum, const std::string& channel, int64_t timestamp,
                  std::span<const uint8_t> data) {
  uint8_t header[kHeaderBytes];
  PutBigEndian(kSyncWord, 4, header);
  PutBigEndian(static_cast<uint64_t>(eventnum), 8, header + 4);
  PutBigEndian(static_cast<uint64_t>(timestamp), 8, header + 12);
  PutBigEndian(channel.size(), 4, header + 20);
  PutBigEndian(data.size(), 4, header + 24);
  uint32_t crc = Crc32c(std::span<const uint8_t>(header, kHeaderBytes));
  crc = Crc32c(channel, crc);
  return Crc32c(data, crc);
}

}  // namespace

std::vector<uint8_t> SealFor(int64_t eventnum, const std::string& channel, int64_t timestamp,
                             std::span<const uint8_t> data) {
  const uint32_t crc = EventCrc(eventnum, channel, timestamp, data);
  std::vector<uint8_t> seal(kSealMagic, kSealMagic + sizeof kSealMagic);
  seal.resize(kSealBytes);
  PutBigEndian(crc, 4, seal.data() + sizeof kSealMagic);
  return seal;
}

LogReader::LogReader(const std::string& path) : path_(path) {
  std::error_code error;
  file_bytes_ = static_cast<int64_t>(std::filesystem::file_size(path, error));
  CHER_THROW_UNLESS(!error, "cannot read log ", path, ": ", error.message());
  file_ = std::fopen(path.c_str(), "rb");
  CHER_THROW_UNLESS(file_ != nullptr, "cannot open log ", path, ": ", std::strerror(errno));
}

LogReader::~LogReader() {
  if (file_) std::fclose(file_);
}

LogReader::Raw LogReader::RawDamage(LogDamage::Kind kind, int64_t offset, std::string reason) {
  Raw raw;
  raw.damage = LogDamage{kind, offset, events_read_, std::move(reason), false};
  return raw;
}

LogReader::Raw LogReader::ReadRaw() {
  const int64_t offset = position_;
  const int64_t remaining = file_bytes_ - offset;
  if (remaining == 0) return Raw{};
  uint8_t header[kHeaderBytes];
  CHER_THROW_UNLESS(fseeko(file_, offset, SEEK_SET) == 0, "cannot seek in ", path_);
  const size_t got = std::fread(header, 1, sizeof header, file_);
  if (static_cast<int64_t>(got) < kHeaderBytes) {
    return RawDamage(LogDamage::Kind::kTruncated, offset,
                     "truncated: an event header needs " + std::to_string(kHeaderBytes) +
                         " bytes, only " + std::to_string(got) + " remain");
  }
  const uint32_t sync = static_cast<uint32_t>(BigEndian(header, 4));
  if (sync != kSyncWord) {
    char text[96];
    std::snprintf(text, sizeof text,
                  "corrupted: expected the event sync word 0xEDA1DA01, found 0x%08X", sync);
    return RawDamage(LogDamage::Kind::kCorrupted, offset, text);
  }
  const int64_t channel_bytes = static_cast<int32_t>(BigEndian(header + 20, 4));
  const int64_t data_bytes = static_cast<int32_t>(BigEndian(header + 24, 4));
  if (channel_bytes <= 0 || channel_bytes > kMaxChannelBytes) {
    return RawDamage(LogDamage::Kind::kCorrupted, offset,
                     "corrupted: channel length " + std::to_string(channel_bytes) +
                         ", expected 1.." + std::to_string(kMaxChannelBytes));
  }
  if (data_bytes < 0) {
    return RawDamage(LogDamage::Kind::kCorrupted, offset,
                     "corrupted: data length " + std::to_string(data_bytes) + " is negative");
  }
  const int64_t body = remaining - kHeaderBytes;
  if (channel_bytes + data_bytes > body) {
    return RawDamage(LogDamage::Kind::kTruncated, offset,
                     "truncated: the event needs " + std::to_string(channel_bytes + data_bytes) +
                         " bytes after its header, only " + std::to_string(body) + " remain");
  }
  Raw raw;
  LogEvent& out = raw.event.emplace();
  out.offset = offset;
  out.eventnum = static_cast<int64_t>(BigEndian(header + 4, 8));
  out.timestamp = static_cast<int64_t>(BigEndian(header + 12, 8));
  out.channel.resize(static_cast<size_t>(channel_bytes));
  out.data.resize(static_cast<size_t>(data_bytes));
  const bool read =
      std::fread(out.channel.data(), 1, out.channel.size(), file_) == out.channel.size() &&
      std::fread(out.data.data(), 1, out.data.size(), file_) == out.data.size();
  if (!read) {
    return RawDamage(LogDamage::Kind::kTruncated, offset,
                     "the event could not be read: " + std::string(std::strerror(errno)));
  }
  raw.end = offset + kHeaderBytes + channel_bytes + data_bytes;
  position_ = raw.end;
  return raw;
}

std::optional<LogEvent> LogReader::Stop(LogDamage::Kind kind, int64_t offset, std::string reason,
                                        bool tail) {
  ended_ = true;
  damage_ = LogDamage{kind, offset, events_read_, std::move(reason), tail};
  return std::nullopt;
}

std::optional<LogEvent> LogReader::Next() {
  if (ended_) return std::nullopt;
  Raw current = pending_ ? std::move(*pending_) : ReadRaw();
  pending_.reset();
  if (!current.event) {
    ended_ = true;
    if (current.damage) {
      damage_ = current.damage;
      damage_->events_read = events_read_;
      // a cut-short event leaves nothing readable after it
      damage_->tail = damage_->kind == LogDamage::Kind::kTruncated;
    }
    return std::nullopt;
  }
  LogEvent& event = *current.event;
  if (event.channel == kSealChannel) {
    return Stop(
        LogDamage::Kind::kCorrupted, event.offset,
        "corrupted: a seal at byte " + std::to_string(event.offset) + " follows no unsealed event",
        false);
  }
  Raw next = ReadRaw();
  if (next.event && next.event->channel == kSealChannel) {
    const std::vector<uint8_t> expected =
        SealFor(event.eventnum, event.channel, event.timestamp, event.data);
    // the seal's own header is fixed by its event's: the next number, the same time
    if (next.event->eventnum != event.eventnum + 1 || next.event->timestamp != event.timestamp) {
      return Stop(LogDamage::Kind::kChecksum, next.event->offset,
                  "checksum mismatch: the seal's header does not follow its event's (event " +
                      std::to_string(next.event->eventnum) + " at time " +
                      std::to_string(next.event->timestamp) + " after event " +
                      std::to_string(event.eventnum) + " at " + std::to_string(event.timestamp) +
                      ")",
                  false);
    }
    if (next.event->data != expected) {
      const bool is_seal = next.event->data.size() == kSealBytes &&
                           std::memcmp(next.event->data.data(), kSealMagic, 8) == 0;
      char text[200];
      if (is_seal) {
        std::snprintf(text, sizeof text,
                      "checksum mismatch: the event on %s does not match its seal (CRC-32C "
                      "0x%08X in the seal, 0x%08X of the bytes)",
                      event.channel.c_str(),
                      static_cast<uint32_t>(BigEndian(next.event->data.data() + 8, 4)),
                      static_cast<uint32_t>(BigEndian(expected.data() + 8, 4)));
      } else {
        std::snprintf(text, sizeof text, "corrupted: the seal after the event on %s is malformed",
                      event.channel.c_str());
      }
      return Stop(LogDamage::Kind::kChecksum, event.offset, text, false);
    }
    seen_seal_ = true;
    ++sealed_events_;
    ++events_read_;
    good_bytes_ = next.end;
    return std::move(current.event);
  }
  if (seen_seal_) {
    // a sealed log's event without its seal: cut short when nothing follows it
    const bool tail = !next.event;
    return Stop(LogDamage::Kind::kUnsealed, event.offset,
                tail ? "the last event (on " + event.channel + ") has no seal: a write cut short"
                     : "the event on " + event.channel + " has no seal",
                tail);
  }
  // no seals so far: a log written without them
  ++events_read_;
  good_bytes_ = current.end;
  pending_ = std::move(next);
  return std::move(current.event);
}

}  // namespace cher::transport
