#pragma once
/// @file
/// One real LCM on `memq://` shared by several components of one process (a learner and its
/// actors in a unit test), each through a Transport of its own. LCM's memq carries every message
/// of the process (encoded, published and dispatched by LCM itself); the bus's thread handles it
/// and hands each message to every endpoint with a matching subscription, whose own HandleTimeout
/// then runs the handler on the component's thread, as a separate LCM instance would.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "common/transport/lcm_transport.h"

namespace cher::support {

class MemqBus {
 public:
  /// Opens LCM on memq:// and starts the thread that dispatches it.
  MemqBus();
  /// Stops that thread. @pre every endpoint is gone.
  ~MemqBus();
  MemqBus(const MemqBus&) = delete;
  MemqBus& operator=(const MemqBus&) = delete;

  /// A transport for one component: what it publishes goes through the bus's LCM to every
  /// endpoint subscribed to the channel (itself included, as with LCM). @pre the bus outlives it.
  std::unique_ptr<transport::Transport> NewEndpoint();

  /// Messages LCM has delivered to the bus so far.
  int64_t delivered() const;

 private:
  class Endpoint;
  void Deliver(const std::string& channel, std::span<const uint8_t> bytes);
  void Remove(Endpoint* endpoint);

  transport::LcmTransport lcm_;
  mutable std::mutex mutex_;  // guards endpoints_ and delivered_
  std::vector<Endpoint*> endpoints_;
  int64_t delivered_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace cher::support
