#pragma once
/// @file
/// The transport seam: components publish and subscribe raw bytes through this interface and
/// never construct `lcm::LCM` themselves, so they can be tested on `memq://` or a fake.

#include <cstdint>
#include <functional>
#include <map>
#include <span>
#include <string>

namespace cher::transport {

/// A message handler: receives the channel and the raw bytes (valid only during the call).
/// Handlers may throw; the transport catches the exception and raises it from HandleTimeout.
using Handler = std::function<void(const std::string& channel, std::span<const uint8_t> bytes)>;

/// Identifies a subscription for Unsubscribe.
using SubscriptionId = int64_t;

/// LCM's own per-subscription queue length: the newest message is silently dropped when full.
inline constexpr int kLcmDefaultQueueCapacity = 30;

/// Options of one subscription.
struct SubscribeOptions {
  /// Messages held for this subscription between HandleTimeout calls; 0 means unlimited (for a
  /// receiver that drains it in a dedicated thread and bounds its own queue).
  int queue_capacity = kLcmDefaultQueueCapacity;
};

/// The sends the system refused (UDP: sendmsg failed — a full send queue, a firewall rule), each
/// dropped like a datagram lost on the wire.
struct PublishRefusals {
  int64_t total = 0;
  /// By the channel's last part (`WEIGHTS` for CHER/<run>/WEIGHTS; a channel without '/' whole).
  std::map<std::string, int64_t> by_stream;
  int last_errno = 0;  ///< the last refusal's errno (0: none yet)
};

/// Publishes and receives raw message bytes on named channels. One thread calls HandleTimeout;
/// Publish may be called from any thread.
class Transport {
 public:
  virtual ~Transport() = default;

  /// Sends `bytes` on `channel`. A send the system refuses is counted (refusals()) and dropped:
  /// LCM promises no delivery, so every receiver already lives with a lost message.
  /// @throws cher::Error for a message no transport could send (over LCM's size limit), or once
  /// every publish has been refused for the transport's refusal limit (LcmTransport).
  virtual void Publish(const std::string& channel, std::span<const uint8_t> bytes) = 0;

  /// What the system refused so far (nothing, for a transport that cannot be refused).
  virtual PublishRefusals refusals() const { return {}; }

  /// Calls `handler` for every message on a channel matching `channel_regex` (a regular
  /// expression implicitly anchored at both ends), from within HandleTimeout.
  /// @throws cher::Error when the subscription cannot be made.
  SubscriptionId Subscribe(const std::string& channel_regex, Handler handler,
                           SubscribeOptions options = {}) {
    return DoSubscribe(channel_regex, std::move(handler), options);
  }

  /// Where this transport talks (an LCM URL), for logs and the CONFIG message.
  virtual const std::string& url() const = 0;

  /// Ends a subscription; its handler is never called again. Unknown ids are ignored.
  virtual void Unsubscribe(SubscriptionId id) = 0;

  /// Waits up to `timeout_ms` for one message and dispatches it to its handlers. Returns true
  /// when a message was handled, false on timeout.
  /// @throws the first exception a handler threw during this call, after dispatch finished;
  /// cher::Error when the transport itself fails.
  virtual bool HandleTimeout(int timeout_ms) = 0;

 protected:
  /// Implements Subscribe.
  virtual SubscriptionId DoSubscribe(const std::string& channel_regex, Handler handler,
                                     SubscribeOptions options) = 0;
};

}  // namespace cher::transport
