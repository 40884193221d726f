#pragma once
/// @file
/// Reading an LCM eventlog (a bus log from lcm-logger, or a learner's journal.lcm) event by event
/// through LCM's eventlog API, safely: LCM 1.3.1's reader trusts every length in an event header
/// (a negative data length makes it calloc(0) and then write through the pointer, a huge one
/// allocates it, a missing sync word makes it skip silently), so each header is checked against
/// the bytes left in the file before LCM reads the event. Damage ends the read, and says where.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

struct _lcm_eventlog_t;

namespace cher::inspect {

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
  int64_t offset = 0;  ///< byte offset at which the unreadable part begins
  int64_t events_read = 0;
  std::string reason;  ///< what was expected there and what came
};

/// Reads an LCM eventlog in file order.
class LogReader {
 public:
  /// Opens `path` for reading. @throws cher::Error when the file cannot be opened.
  explicit LogReader(const std::string& path);
  ~LogReader();
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;

  /// The next event, or nothing at the end of the file or at damage (then damage() says where).
  std::optional<LogEvent> Next();

  /// Set once Next() stopped before the end of the file.
  const std::optional<LogDamage>& damage() const { return damage_; }
  /// Size of the file in bytes (when opened).
  int64_t file_bytes() const { return file_bytes_; }
  /// Events returned so far.
  int64_t events_read() const { return events_read_; }

 private:
  std::optional<LogEvent> Stop(int64_t offset, std::string reason);

  std::string path_;
  _lcm_eventlog_t* log_ = nullptr;
  int64_t file_bytes_ = 0;
  int64_t events_read_ = 0;
  bool ended_ = false;
  std::optional<LogDamage> damage_;
};

}  // namespace cher::inspect
