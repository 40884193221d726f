#include "support/memq_bus.h"

#include <algorithm>
#include <chrono>
#include <exception>
#include <utility>

namespace cher::support {

// One component's side of the bus: its subscriptions, and the messages that matched them,
// waiting for its HandleTimeout.
class MemqBus::Endpoint final : public transport::Transport {
 public:
  explicit Endpoint(MemqBus* bus) : bus_(bus) {}
  ~Endpoint() override { bus_->Remove(this); }

  const std::string& url() const override { return bus_->lcm_.url(); }

  void Publish(const std::string& channel, std::span<const uint8_t> bytes) override {
    bus_->lcm_.Publish(channel, bytes);
  }

  void Unsubscribe(transport::SubscriptionId id) override {
    std::lock_guard<std::mutex> lock(mutex_);
    subscriptions_.erase(id);
    std::erase_if(queue_, [id](const Message& m) { return m.subscription == id; });
  }

  bool HandleTimeout(int timeout_ms) override {
    Message message;
    transport::Handler handler;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      if (!ready_.wait_for(lock, std::chrono::milliseconds(std::max(timeout_ms, 0)),
                           [this] { return !queue_.empty(); })) {
        return false;
      }
      message = std::move(queue_.front());
      queue_.pop_front();
      const auto found = subscriptions_.find(message.subscription);
      if (found == subscriptions_.end()) return true;  // unsubscribed meanwhile
      --found->second.queued;
      handler = found->second.handler;
    }
    handler(message.channel, message.bytes);  // an exception goes to the caller, as LCM's does
    return true;
  }

  // From the bus's thread: queues the message for every subscription it matches, dropping it
  // for one whose queue is full, as LCM does.
  void Offer(const std::string& channel, std::span<const uint8_t> bytes) {
    std::lock_guard<std::mutex> lock(mutex_);
    bool queued = false;
    for (auto& [id, subscription] : subscriptions_) {
      if (!std::regex_match(channel, subscription.pattern)) continue;
      const int capacity = subscription.options.queue_capacity;
      if (capacity > 0 && subscription.queued >= capacity) continue;
      ++subscription.queued;
      queue_.push_back({id, channel, std::vector<uint8_t>(bytes.begin(), bytes.end())});
      queued = true;
    }
    if (queued) ready_.notify_one();
  }

 private:
  struct Subscription {
    std::regex pattern;
    transport::Handler handler;
    transport::SubscribeOptions options;
    int queued = 0;
  };
  struct Message {
    transport::SubscriptionId subscription = 0;
    std::string channel;
    std::vector<uint8_t> bytes;
  };

  transport::SubscriptionId DoSubscribe(const std::string& channel_regex,
                                        transport::Handler handler,
                                        transport::SubscribeOptions options) override {
    std::lock_guard<std::mutex> lock(mutex_);
    const transport::SubscriptionId id = next_id_++;
    subscriptions_[id] = {std::regex(channel_regex), std::move(handler), options, 0};
    return id;
  }

  MemqBus* bus_;
  std::mutex mutex_;
  std::condition_variable ready_;
  std::map<transport::SubscriptionId, Subscription> subscriptions_;
  std::deque<Message> queue_;
  transport::SubscriptionId next_id_ = 1;
};

MemqBus::MemqBus() : lcm_("memq://") {
  // every channel, unbounded: the endpoints bound their own queues
  transport::SubscribeOptions all;
  all.queue_capacity = 0;
  lcm_.Subscribe(
      ".*",
      [this](const std::string& channel, std::span<const uint8_t> bytes) {
        Deliver(channel, bytes);
      },
      all);
  thread_ = std::thread([this] {
    while (!stop_.load()) lcm_.HandleTimeout(20);
  });
}

MemqBus::~MemqBus() {
  stop_.store(true);
  thread_.join();
}

std::unique_ptr<transport::Transport> MemqBus::NewEndpoint() {
  auto endpoint = std::make_unique<Endpoint>(this);
  std::lock_guard<std::mutex> lock(mutex_);
  endpoints_.push_back(endpoint.get());
  return endpoint;
}

int64_t MemqBus::delivered() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return delivered_;
}

void MemqBus::Deliver(const std::string& channel, std::span<const uint8_t> bytes) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++delivered_;
  for (Endpoint* endpoint : endpoints_) endpoint->Offer(channel, bytes);
}

void MemqBus::Remove(Endpoint* endpoint) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::erase(endpoints_, endpoint);
}

}  // namespace cher::support
