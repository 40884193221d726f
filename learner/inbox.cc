#include "learner/inbox.h"

#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "learner/run_files.h"

namespace cher::learner {

namespace t = cher::transport;

Inbox::Inbox(t::Transport* transport, const std::string& run_id, const t::ExpectedDims& dims,
             int capacity)
    : transport_(transport), run_id_(run_id), capacity_(static_cast<size_t>(capacity)) {
  header_expect_.run_id = run_id;
  full_expect_.run_id = run_id;
  full_expect_.dims = dims;
  t::SubscribeOptions unlimited;
  unlimited.queue_capacity = 0;  // drained here, bounded by our own queue
  transport_->Subscribe(
      t::ChannelName(run_id, t::Stream::kTransitions),
      [this](const std::string&, std::span<const uint8_t> bytes) { OnChunk(bytes); }, unlimited);
  transport_->Subscribe(
      t::ChannelName(run_id, t::Stream::kEpisodes),
      [this](const std::string&, std::span<const uint8_t> bytes) {
        OnMessage<EpisodeSummary>(bytes);
      },
      unlimited);
  transport_->Subscribe(
      t::ChannelName(run_id, t::Stream::kHeartbeat),
      [this](const std::string&, std::span<const uint8_t> bytes) { OnMessage<Heartbeat>(bytes); },
      unlimited);
}

Inbox::~Inbox() { Stop(); }

void Inbox::Start() {
  thread_ = std::thread([this] { Run(); });
}

void Inbox::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void Inbox::Run() {
  try {
    while (!stop_) transport_->HandleTimeout(50);
  } catch (const std::exception& e) {
    std::lock_guard lock(mutex_);
    thread_error_ = e.what();
  }
  ready_.notify_all();
}

void Inbox::Reject(const t::DecodeError& error, std::optional<ActorKey> who) {
  std::lock_guard lock(mutex_);
  // a foreign run is nobody of ours to blame
  if (who && error.reason != t::RejectReason::kForeignRun) {
    counters_.by_actor[*who].Add(error);
  } else {
    counters_.unattributed.Add(error);
  }
  last_rejection_ = error.message;
}

void Inbox::Push(Inbound item) {
  {
    std::lock_guard lock(mutex_);
    if (queue_.size() >= capacity_) {
      ++counters_.overflow;
      return;
    }
    ++counters_.received;
    queue_.push_back(std::move(item));
  }
  ready_.notify_one();
}

void Inbox::OnChunk(std::span<const uint8_t> bytes) {
  // the raw walk (fingerprint, lengths, run, limits) first: until it passes nobody is named
  t::Decoded<TransitionChunk> decoded = t::DecodeUnchecked<TransitionChunk>(bytes, header_expect_);
  if (!decoded.ok()) {
    Reject(decoded.error(), std::nullopt);
    return;
  }
  // the chunk decoded: a failed check blames the actor it names
  if (auto error = t::CheckMessage(decoded.value(), full_expect_)) {
    Reject(*error, ActorKey{decoded.value().actor_id, decoded.value().actor_incarnation});
    return;
  }
  ReceivedChunk received;
  received.chunk = std::move(decoded).value();
  received.bytes.assign(bytes.begin(), bytes.end());
  received.received_utime = NowUtime();
  Push(std::move(received));
}

template <typename Message>
void Inbox::OnMessage(std::span<const uint8_t> bytes) {
  t::Decoded<Message> decoded = t::Decode<Message>(bytes, full_expect_);
  if (!decoded.ok()) {
    Reject(decoded.error(), std::nullopt);  // episodes and heartbeats blame nobody
    return;
  }
  Push(std::move(decoded).value());
}

std::optional<Inbound> Inbox::Pop(int wait_ms) {
  std::unique_lock lock(mutex_);
  if (queue_.empty()) {
    ready_.wait_for(lock, std::chrono::milliseconds(wait_ms),
                    [this] { return !queue_.empty() || !thread_error_.empty(); });
  }
  if (queue_.empty()) return std::nullopt;
  Inbound item = std::move(queue_.front());
  queue_.pop_front();
  return item;
}

size_t Inbox::pending() const {
  std::lock_guard lock(mutex_);
  return queue_.size();
}

InboxCounters Inbox::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

std::string Inbox::last_rejection() const {
  std::lock_guard lock(mutex_);
  return last_rejection_;
}

std::string Inbox::thread_error() const {
  std::lock_guard lock(mutex_);
  return thread_error_;
}

}  // namespace cher::learner
