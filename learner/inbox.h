#pragma once
/// @file
/// The learner's receiving side: a dedicated thread drains LCM (queue capacity 0, so LCM never
/// drops silently), checks every message before decoding it, and hands what passes to the
/// learner through a bounded queue whose overflow is counted.

#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "common/messages/messages.h"
#include "common/transport/transport.h"
#include "common/transport/validation.h"

namespace cher::learner {

/// A chunk as received: decoded, and its bytes (for the journal).
struct ReceivedChunk {
  TransitionChunk chunk;
  std::vector<uint8_t> bytes;
  int64_t received_utime = 0;
};

/// One item of the inbox.
using Inbound = std::variant<ReceivedChunk, EpisodeSummary, Heartbeat>;

/// Who a rejected message is blamed on.
struct ActorKey {
  int32_t actor_id = 0;
  int64_t incarnation = 0;
  auto operator<=>(const ActorKey&) const = default;
};

/// Rejection counts so far: per actor where the message named one, else unattributed.
struct InboxCounters {
  std::map<ActorKey, transport::RejectCounts> by_actor;
  transport::RejectCounts unattributed;
  int64_t overflow = 0;  ///< items dropped because the bounded queue was full
  int64_t received = 0;  ///< messages that passed every check
};

/// Receives TRANSITIONS, EPISODES and HEARTBEAT of one run on its own thread.
class Inbox {
 public:
  /// Subscribes on `transport` (which this thread alone then handles) for `run_id`; chunks must
  /// have `dims`. @pre the transport outlives the inbox.
  Inbox(transport::Transport* transport, const std::string& run_id,
        const transport::ExpectedDims& dims, int capacity);
  ~Inbox();
  Inbox(const Inbox&) = delete;
  Inbox& operator=(const Inbox&) = delete;

  /// Starts the receiving thread.
  void Start();
  /// Stops it (within about 50 ms) and joins it.
  void Stop();

  /// Takes the oldest item, waiting up to `wait_ms` for one.
  std::optional<Inbound> Pop(int wait_ms);

  /// Items waiting.
  size_t pending() const;
  /// A copy of the counters.
  InboxCounters counters() const;
  /// The last rejection's message, for logs ("" when none).
  std::string last_rejection() const;
  /// An error that stopped the receiving thread ("" while it runs).
  std::string thread_error() const;

 private:
  void Run();
  void OnChunk(std::span<const uint8_t> bytes);
  /// Decodes and queues an episode summary or a heartbeat.
  template <typename Message>
  void OnMessage(std::span<const uint8_t> bytes);
  void Push(Inbound item);
  void Reject(const transport::DecodeError& error, std::optional<ActorKey> who);

  transport::Transport* transport_;
  std::string run_id_;
  transport::Expectations header_expect_;  // run and limits: checked before decoding
  transport::Expectations full_expect_;    // plus dimensions: checked after, so it is blamed
  size_t capacity_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<Inbound> queue_;
  InboxCounters counters_;
  std::string last_rejection_;
  std::string thread_error_;
};

}  // namespace cher::learner
