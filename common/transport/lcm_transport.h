#pragma once
/// @file
/// The real Transport: LCM 1.3.1 over any URL (`memq://` in unit tests, `udpm://...` in runs).

#include <chrono>
#include <cstdint>
#include <exception>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>

#include "common/transport/transport.h"

namespace lcm {
class LCM;
class Subscription;
struct ReceiveBuffer;
}  // namespace lcm

namespace cher::transport {

/// The receive buffer every udpm URL asks for (8 MiB; the kernel caps it at net.core.rmem_max).
inline constexpr int64_t kRecvBufSize = 8388608;

/// Adds `recv_buf_size=8388608` to a `udpm://` URL that does not set it; other URLs are
/// returned unchanged.
std::string NormalizeLcmUrl(std::string_view url);

/// The multicast TTL a `udpm://` URL asks for (`ttl=N`; LCM's default, 0, when it names none):
/// 0 keeps the run's traffic on its own host, 1 spans a LAN. @throws cher::Error for a ttl that
/// is no number in [0, 255].
int UrlTtl(const std::string& url);

/// "errno 1, Operation not permitted", or "no errno" for 0.
std::string ErrnoText(int error);

/// Transport over a real `lcm::LCM`. Handlers run inside HandleTimeout, on the calling thread;
/// an exception a handler throws is caught there (LCM calls handlers from C) and rethrown once
/// LCM's dispatch has returned.
class LcmTransport final : public Transport {
 public:
  /// Opens LCM on NormalizeLcmUrl(url).
  /// @throws cher::Error when LCM cannot start; for udpm:// the message says how to add the
  /// multicast route LCM needs even with ttl=0 (`ip route add 224.0.0.0/4 dev lo`).
  explicit LcmTransport(std::string_view url);
  /// Ends every subscription and closes LCM.
  ~LcmTransport() override;

  LcmTransport(const LcmTransport&) = delete;
  LcmTransport& operator=(const LcmTransport&) = delete;

  /// The URL LCM was opened with, after NormalizeLcmUrl.
  const std::string& url() const override { return url_; }

  /// @copydoc Transport::Publish
  void Publish(const std::string& channel, std::span<const uint8_t> bytes) override;
  /// @copydoc Transport::refusals
  PublishRefusals refusals() const override;
  /// How long every publish may be refused, none getting through, before Publish throws (the
  /// process then stops, the errno in its reason): a process nobody hears from for that long is
  /// dead to its peers anyway. Default: never.
  void SetRefusalLimit(double seconds) { refusal_limit_s_ = seconds; }
  /// @copydoc Transport::Unsubscribe
  /// @throws cher::Error when called from inside a handler (LCM is iterating its handlers).
  void Unsubscribe(SubscriptionId id) override;
  /// @copydoc Transport::HandleTimeout
  bool HandleTimeout(int timeout_ms) override;

  /// Handler exceptions caught but not rethrown because an earlier one of the same dispatch was.
  int64_t suppressed_handler_errors() const { return suppressed_handler_errors_; }

 private:
  struct Entry;

  SubscriptionId DoSubscribe(const std::string& channel_regex, Handler handler,
                             SubscribeOptions options) override;
  /// Called by LCM from C: stores every exception for HandleTimeout instead of throwing.
  static void Dispatch(const lcm::ReceiveBuffer* rbuf, const std::string& channel,
                       Entry* entry) noexcept;

  std::string url_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::map<SubscriptionId, std::unique_ptr<Entry>> entries_;
  SubscriptionId next_id_ = 1;
  // the refusals, and since when every publish has been refused (a success clears it); Publish
  // may run on several threads
  mutable std::mutex refusals_mutex_;
  PublishRefusals refusals_;
  std::optional<std::chrono::steady_clock::time_point> refused_since_;
  double refusal_limit_s_ = std::numeric_limits<double>::infinity();
  std::exception_ptr handler_error_;
  int64_t suppressed_handler_errors_ = 0;
  bool dispatching_ = false;
};

}  // namespace cher::transport
