#pragma once
/// @file
/// LCM eventlogs (a bus log from lcm-logger, a learner's journal.lcm): reading them event by
/// event safely, and the seals that make a journal verifiable.
///
/// Reading: LCM 1.3.1's reader trusts every length in an event header (a negative data length
/// makes it calloc(0) and then write through the pointer, a huge one allocates it, a missing sync
/// word makes it skip silently, and it prints "Invalid header after log data" to stderr when the
/// event after a sound one is damaged), so events are read here, with each header checked
/// against the bytes left in the file. Damage ends the read, and says where and what.
///
/// Seals: after every event it writes, the journal writes a seal event on kSealChannel, numbered
/// next and stamped with the event's time, whose data is "CHERSEAL" and the CRC-32C of the event
/// before it as the file holds it (header, channel, data), so every byte is checked. A seal is an
/// ordinary LCM event, so lcm-logplayer and lcm-spy read a sealed journal as before (spy lists
/// the seal channel with an unknown type). The reader verifies each seal and hands only the
/// sealed events to its caller; a log without seals (a bus log, a journal written before seals)
/// reads as before, its events counted unsealed.

#include <cstdint>
#include <cstdio>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace cher::transport {

/// The channel of a journal's seal events.
inline constexpr const char* kSealChannel = "CHER_JOURNAL_SEAL";

/// A seal's data for the event (eventnum, channel, timestamp, data): "CHERSEAL" and the CRC,
/// big-endian.
std::vector<uint8_t> SealFor(int64_t eventnum, const std::string& channel, int64_t timestamp,
                             std::span<const uint8_t> data);

/// One event of a log.
struct LogEvent {
  int64_t eventnum = 0;   ///< LCM's event number
  int64_t timestamp = 0;  ///< receive (or journal) time, microseconds since the Unix epoch
  std::string channel;
  std::vector<uint8_t> data;
  int64_t offset = 0;  ///< byte offset of the event's sync word in the file
};

/// Where and why a read stopped before the end of the file.
struct LogDamage {
  enum class Kind {
    kTruncated,  ///< an event runs past the end of the file
    kCorrupted,  ///< a header that cannot be an event's (sync word, lengths), or a stray seal
    kChecksum,   ///< an event whose bytes do not match its seal
    kUnsealed,   ///< an event without its seal in a sealed log
  };
  Kind kind = Kind::kCorrupted;
  int64_t offset = 0;  ///< byte offset at which the unreadable part begins
  int64_t events_read = 0;
  std::string reason;  ///< what was expected there and what came
  /// No complete event follows the damage: a write cut short at the end of the file (a killed
  /// writer), which a resumed writer cuts away. Anything else is damage inside the file.
  bool tail = false;
  bool torn_tail() const { return tail && (kind == Kind::kTruncated || kind == Kind::kUnsealed); }
};

/// Reads an LCM eventlog in file order.
class LogReader {
 public:
  /// Opens `path` for reading. @throws cher::Error when the file cannot be opened.
  explicit LogReader(const std::string& path);
  ~LogReader();
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;

  /// The next event (never a seal), or nothing at the end of the file or at damage (then
  /// damage() says where).
  std::optional<LogEvent> Next();

  /// Set once Next() stopped before the end of the file.
  const std::optional<LogDamage>& damage() const { return damage_; }
  /// Size of the file in bytes (when opened).
  int64_t file_bytes() const { return file_bytes_; }
  /// Events returned so far (seals not counted).
  int64_t events_read() const { return events_read_; }
  /// Of them, the events whose seal was verified, and those read without one (a log, or the
  /// part of a log, written before seals).
  int64_t sealed_events() const { return sealed_events_; }
  int64_t unsealed_events() const { return events_read_ - sealed_events_; }
  /// Where the events read so far end (their seals included): the length a torn log is cut to.
  int64_t good_bytes() const { return good_bytes_; }

 private:
  // one event as it stands in the file, or the damage in its place; neither at the end
  struct Raw {
    std::optional<LogEvent> event;
    std::optional<LogDamage> damage;
    int64_t end = 0;  ///< offset just past the event
  };
  Raw ReadRaw();
  Raw RawDamage(LogDamage::Kind kind, int64_t offset, std::string reason);
  std::optional<LogEvent> Stop(LogDamage::Kind kind, int64_t offset, std::string reason, bool tail);

  std::string path_;
  std::FILE* file_ = nullptr;
  int64_t file_bytes_ = 0;
  int64_t position_ = 0;
  int64_t events_read_ = 0;
  int64_t sealed_events_ = 0;
  int64_t good_bytes_ = 0;
  bool seen_seal_ = false;
  bool ended_ = false;
  std::optional<Raw> pending_;  // read ahead to see whether a seal follows
  std::optional<LogDamage> damage_;
};

}  // namespace cher::transport
