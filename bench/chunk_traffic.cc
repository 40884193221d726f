#include "bench/chunk_traffic.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <thread>
#include <variant>

#include "common/config/run_config.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/util/process.h"

namespace cher::bench {

namespace t = cher::transport;
using Clock = std::chrono::steady_clock;

int64_t PublishChunks(t::Transport& transport, const std::string& run_id, TransitionChunk chunk,
                      int actor_id, double seconds, double per_second) {
  chunk.actor_id = actor_id;
  chunk.actor_incarnation = 1000 + actor_id;
  const std::string channel = t::ChannelName(run_id, t::Stream::kTransitions);
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration<double>(seconds);
  int64_t sent = 0;
  for (auto now = start; now < end; now = Clock::now()) {
    if (per_second > 0) {
      const auto due = start + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double>(sent / per_second));
      if (due >= end) break;
      std::this_thread::sleep_until(due);
    }
    chunk.seq = sent;
    chunk.actor_steps = (sent + 1) * chunk.num_steps;
    chunk.utime = NowUtime();
    transport.Publish(channel, t::Encode(chunk));
    ++sent;
  }
  return sent;
}

std::unique_ptr<learner::Inbox> StartInbox(t::Transport* transport, const std::string& run_id,
                                           const TransitionChunk& prototype) {
  auto inbox =
      std::make_unique<learner::Inbox>(transport, run_id,
                                       t::ExpectedDims{prototype.obs_dim, prototype.context_dim,
                                                       prototype.goal_dim, prototype.action_dim},
                                       config::LearnerSection{}.ingest_queue);
  inbox->Start();
  return inbox;
}

ChunkArrivals DrainChunks(learner::Inbox& inbox, double seconds, int quiet_ms) {
  ChunkArrivals arrivals;
  std::map<int32_t, int64_t> next_seq;
  const auto start = Clock::now();
  auto last = start;
  while (Clock::now() - start < std::chrono::duration<double>(seconds) ||
         Clock::now() - last < std::chrono::milliseconds(quiet_ms)) {
    auto item = inbox.Pop(20);
    if (!item) continue;
    if (auto* chunk = std::get_if<learner::ReceivedChunk>(&*item)) {
      last = Clock::now();
      ++arrivals.received;
      arrivals.bytes += static_cast<int64_t>(chunk->bytes.size());
      int64_t& expected = next_seq[chunk->chunk.actor_id];
      if (chunk->chunk.seq < expected) ++arrivals.out_of_order;
      if (chunk->chunk.seq > expected) arrivals.gaps += chunk->chunk.seq - expected;
      expected = std::max(expected, chunk->chunk.seq + 1);
    }
  }
  arrivals.seconds = std::chrono::duration<double>(last - start).count();
  return arrivals;
}

}  // namespace cher::bench
