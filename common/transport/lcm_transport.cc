#include "common/transport/lcm_transport.h"

#include <cerrno>
#include <cstring>

#include <lcm/lcm-cpp.hpp>

#include <limits>
#include <utility>

#include "common/util/check.h"

namespace cher::transport {

/// One subscription: the handler and where its errors go.
struct LcmTransport::Entry {
  Handler handler;
  std::exception_ptr* error = nullptr;
  int64_t* suppressed = nullptr;
  lcm::Subscription* subscription = nullptr;
};

void LcmTransport::Dispatch(const lcm::ReceiveBuffer* rbuf, const std::string& channel,
                            Entry* entry) noexcept {
  try {
    entry->handler(channel, std::span<const uint8_t>(static_cast<const uint8_t*>(rbuf->data),
                                                     rbuf->data_size));
  } catch (...) {
    if (*entry->error) {
      ++*entry->suppressed;
    } else {
      *entry->error = std::current_exception();
    }
  }
}

std::string NormalizeLcmUrl(std::string_view url) {
  std::string out(url);
  if (!url.starts_with("udpm://") || url.find("recv_buf_size=") != std::string_view::npos) {
    return out;
  }
  const size_t query = out.find('?');
  if (query == std::string::npos) {
    out += '?';
  } else if (out.back() != '?' && out.back() != '&') {
    out += '&';
  }
  return out + "recv_buf_size=" + std::to_string(kRecvBufSize);
}

LcmTransport::LcmTransport(std::string_view url) : url_(NormalizeLcmUrl(url)) {
  lcm_ = std::make_unique<lcm::LCM>(url_);
  // udpm starts its receiving side, with a self test (a datagram to itself), only when first
  // asked for its socket: asked here, so a host whose multicast is refused or unroutable hears
  // it now, in words, instead of LCM aborting in its first handleTimeout on a descriptor of -1
  if (lcm_->good()) {
    if (lcm_->getFileno() >= 0) return;
    lcm_.reset();
    CHER_THROW_UNLESS(false, "LCM's self test on '", url_,
                      "' failed: a datagram it sent to itself did not come back (a firewall that "
                      "refuses or drops this host's multicast, or a multicast route to nowhere; "
                      "LCM printed its own words on stderr)");
  }
  lcm_.reset();
  if (url_.starts_with("udpm://")) {
    CHER_THROW_UNLESS(false, "LCM could not open '", url_,
                      "'. A udpm:// URL needs a multicast route even with ttl=0, and this host "
                      "has none; add a host-local one with `ip route add 224.0.0.0/4 dev lo` "
                      "(as root), or check the group address and port. LCM printed its own "
                      "reason on stderr.");
  }
  CHER_THROW_UNLESS(false, "LCM could not open '", url_,
                    "': expected a URL such as udpm://239.255.76.67:7667?ttl=0 or memq://. LCM "
                    "printed its own reason on stderr.");
}

LcmTransport::~LcmTransport() = default;

int UrlTtl(const std::string& url) {
  const size_t query = url.find('?');
  if (query == std::string::npos) return 0;
  size_t at = query + 1;
  while (at <= url.size()) {
    const size_t end = std::min(url.find('&', at), url.size());
    const std::string option = url.substr(at, end - at);
    if (option.rfind("ttl=", 0) == 0) {
      const std::string digits = option.substr(4);
      CHER_THROW_UNLESS(!digits.empty() && digits.size() <= 3 &&
                            digits.find_first_not_of("0123456789") == std::string::npos &&
                            std::stoi(digits) <= 255,
                        "LCM URL '", url, "' has ttl '", digits, "', expected 0..255");
      return std::stoi(digits);
    }
    at = end + 1;
  }
  return 0;
}

std::string ErrnoText(int error) {
  return error == 0 ? std::string("no errno")
                    : "errno " + std::to_string(error) + ", " + std::strerror(error);
}

void LcmTransport::Publish(const std::string& channel, std::span<const uint8_t> bytes) {
  CHER_THROW_UNLESS(bytes.size() <= static_cast<size_t>(std::numeric_limits<int32_t>::max()),
                    "message on ", channel, " is ", bytes.size(), " bytes, over LCM's limit");
  errno = 0;
  const int rc = lcm_->publish(channel, bytes.data(), static_cast<unsigned int>(bytes.size()));
  const int error = errno;  // LCM returns sendmsg's failure with its errno intact
  const auto now = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(refusals_mutex_);
  if (rc == 0) {
    refused_since_.reset();
    return;
  }
  ++refusals_.total;
  const size_t slash = channel.rfind('/');
  ++refusals_.by_stream[slash == std::string::npos ? channel : channel.substr(slash + 1)];
  refusals_.last_errno = error;
  if (!refused_since_) refused_since_ = now;
  const double refusing_s = std::chrono::duration<double>(now - *refused_since_).count();
  CHER_THROW_UNLESS(refusing_s < refusal_limit_s_, "every LCM publish via ", url_,
                    " has been refused for ", refusing_s, " s (", refusals_.total,
                    " refused in all; the last, ", bytes.size(), " bytes on '", channel,
                    "': ", ErrnoText(error), "); nothing this process sends gets out");
}

PublishRefusals LcmTransport::refusals() const {
  std::lock_guard<std::mutex> lock(refusals_mutex_);
  return refusals_;
}

SubscriptionId LcmTransport::DoSubscribe(const std::string& channel_regex, Handler handler,
                                         SubscribeOptions options) {
  CHER_THROW_UNLESS(handler != nullptr, "subscription to '", channel_regex, "' has no handler");
  CHER_THROW_UNLESS(options.queue_capacity >= 0, "queue capacity for '", channel_regex, "' is ",
                    options.queue_capacity, ", expected >= 0 (0: unlimited)");
  auto entry = std::make_unique<Entry>();
  entry->handler = std::move(handler);
  entry->error = &handler_error_;
  entry->suppressed = &suppressed_handler_errors_;
  entry->subscription = lcm_->subscribeFunction(channel_regex, &Dispatch, entry.get());
  CHER_THROW_UNLESS(entry->subscription != nullptr, "LCM could not subscribe to '", channel_regex,
                    "' (an invalid regular expression?)");
  entry->subscription->setQueueCapacity(options.queue_capacity);
  const SubscriptionId id = next_id_++;
  entries_.emplace(id, std::move(entry));
  return id;
}

void LcmTransport::Unsubscribe(SubscriptionId id) {
  CHER_THROW_UNLESS(!dispatching_, "Unsubscribe(", id, ") called from inside a handler; ",
                    "unsubscribe after HandleTimeout returns");
  const auto it = entries_.find(id);
  if (it == entries_.end()) return;
  lcm_->unsubscribe(it->second->subscription);
  entries_.erase(it);
}

bool LcmTransport::HandleTimeout(int timeout_ms) {
  CHER_THROW_UNLESS(timeout_ms >= 0, "timeout is ", timeout_ms, " ms, expected >= 0");
  dispatching_ = true;
  errno = 0;
  const int rc = lcm_->handleTimeout(timeout_ms);
  const int error = errno;
  dispatching_ = false;
  if (handler_error_) {
    std::exception_ptr error = std::exchange(handler_error_, nullptr);
    std::rethrow_exception(error);
  }
  // a signal (the supervisor's SIGTERM) interrupts LCM's select: nothing was handled, and the
  // caller's loop sees its stop flag
  if (rc < 0 && error == EINTR) return false;
  CHER_THROW_UNLESS(rc >= 0, "LCM handle on ", url_, " failed (", rc, "): ", std::strerror(error));
  return rc > 0;
}

}  // namespace cher::transport
