#include "learner/inbox.h"

#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "learner/run_files.h"

namespace cher::learner {

namespace t = cher::transport;

namespace {

// Validate the raw bytes (fingerprint, lengths, run, limits), decode, convert, then check the
// decoded message; returns the message or the error with whoever it names.
template <typename Plain, typename Lcm = t::LcmType<Plain>>
std::variant<Plain, t::DecodeError> SafeDecode(std::span<const uint8_t> bytes,
                                               const t::Expectations& header,
                                               const t::Expectations& full, bool* attributable) {
  *attributable = false;
  if (auto error = t::ValidateWire<Plain>(bytes, header)) return *error;
  Lcm msg;
  if (msg.decode(bytes.data(), 0, static_cast<int>(bytes.size())) < 0) {
    return t::DecodeError{t::RejectReason::kTruncated, "generated decoder refused the bytes"};
  }
  Plain plain = t::FromLcm(msg);
  *attributable = true;
  if (auto error = t::CheckMessage(plain, full)) return *error;
  return plain;
}

// The chunk in bytes that SafeDecode already decoded once (so they decode).
template <typename Lcm>
TransitionChunk DecodedAgain(std::span<const uint8_t> bytes) {
  Lcm msg;
  msg.decode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return t::FromLcm(msg);
}

}  // namespace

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
      [this](const std::string&, std::span<const uint8_t> bytes) { OnEpisode(bytes); }, unlimited);
  transport_->Subscribe(
      t::ChannelName(run_id, t::Stream::kHeartbeat),
      [this](const std::string&, std::span<const uint8_t> bytes) { OnHeartbeat(bytes); },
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
  bool attributable = false;
  const bool frames = t::IsImageChunk(bytes);
  auto result =
      frames ? SafeDecode<TransitionChunk, cher::lcmt_image_transition_chunk>(
                   bytes, header_expect_, full_expect_, &attributable)
             : SafeDecode<TransitionChunk>(bytes, header_expect_, full_expect_, &attributable);
  if (auto* error = std::get_if<t::DecodeError>(&result)) {
    std::optional<ActorKey> who;
    if (attributable) {
      // the header decoded: blame the actor it names
      const TransitionChunk chunk = frames ? DecodedAgain<cher::lcmt_image_transition_chunk>(bytes)
                                           : DecodedAgain<cher::lcmt_transition_chunk>(bytes);
      who = ActorKey{chunk.actor_id, chunk.actor_incarnation};
    }
    Reject(*error, who);
    return;
  }
  ReceivedChunk received;
  received.chunk = std::move(std::get<TransitionChunk>(result));
  received.bytes.assign(bytes.begin(), bytes.end());
  received.received_utime = NowUtime();
  Push(std::move(received));
}

void Inbox::OnEpisode(std::span<const uint8_t> bytes) {
  bool attributable = false;
  auto result = SafeDecode<EpisodeSummary>(bytes, header_expect_, full_expect_, &attributable);
  if (auto* error = std::get_if<t::DecodeError>(&result)) {
    Reject(*error, std::nullopt);
    return;
  }
  Push(std::move(std::get<EpisodeSummary>(result)));
}

void Inbox::OnHeartbeat(std::span<const uint8_t> bytes) {
  bool attributable = false;
  auto result = SafeDecode<Heartbeat>(bytes, header_expect_, full_expect_, &attributable);
  if (auto* error = std::get_if<t::DecodeError>(&result)) {
    Reject(*error, std::nullopt);
    return;
  }
  Push(std::move(std::get<Heartbeat>(result)));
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
