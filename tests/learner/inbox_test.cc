// Tests learner/inbox.cc over memq://: what passes its checks is handed over in order with its
// bytes, what does not is counted against the actor it names (or unattributed), and a full queue
// counts what it drops instead of dropping it silently.
#include "learner/inbox.h"

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "support/memq_bus.h"
#include "tests/learner/test_chunk.h"

namespace cher::learner {
namespace {

namespace t = cher::transport;
using Clock = std::chrono::steady_clock;

class InboxTest : public ::testing::Test {
 protected:
  t::ExpectedDims Dims() const {
    const rl::TaskShape& s = config::TaskOf(config_).shape;
    return {s.obs_dim, s.context_dim, s.goal_dim, s.action_dim, 0};
  }
  void Send(t::Stream stream, const std::vector<uint8_t>& bytes) {
    sender_->Publish(t::ChannelName(config_.run.run_id, stream), bytes);
  }
  // waits until the inbox has seen `total` messages, passed or refused
  void WaitSeen(const Inbox& dut, int64_t total) {
    const auto deadline = Clock::now() + std::chrono::seconds(5);
    while (Clock::now() < deadline) {
      const InboxCounters c = dut.counters();
      int64_t seen = c.received + c.unattributed.total();
      for (const auto& [key, counts] : c.by_actor) seen += counts.total();
      if (seen >= total) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }

  const config::RunConfig config_ = testing::PointTaskConfig();
  support::MemqBus bus_;
  std::unique_ptr<t::Transport> learner_side_ = bus_.NewEndpoint();
  std::unique_ptr<t::Transport> sender_ = bus_.NewEndpoint();
};

TEST_F(InboxTest, WhatPassesIsHandedOverInOrderAndWhatDoesNotIsCountedAgainstItsSender) {
  Inbox dut(learner_side_.get(), config_.run.run_id, Dims(), 16);
  dut.Start();
  const TransitionChunk chunk = testing::ChunkFor(config_, 0, 7, 0);
  const std::vector<uint8_t> chunk_bytes = t::Encode(chunk);
  Send(t::Stream::kTransitions, chunk_bytes);
  EpisodeSummary episode;
  episode.run_id = config_.run.run_id;
  episode.actor_incarnation = 7;
  episode.length = 50;
  Send(t::Stream::kEpisodes, t::Encode(episode));
  // a chunk of another run, bytes that are no message, and one of actor 1 with the wrong sizes
  TransitionChunk foreign = chunk;
  foreign.run_id = "another-run";
  Send(t::Stream::kTransitions, t::Encode(foreign));
  Send(t::Stream::kTransitions, std::vector<uint8_t>(64, 0xab));
  TransitionChunk wrong = testing::ChunkFor(config_, 1, 9, 0);
  wrong.obs_dim += 1;
  wrong.Resize(wrong.num_steps, 0);
  Send(t::Stream::kTransitions, t::Encode(wrong));
  WaitSeen(dut, 5);

  const std::optional<Inbound> first = dut.Pop(1000);
  ASSERT_TRUE(first.has_value());
  const auto* received = std::get_if<ReceivedChunk>(&*first);
  ASSERT_NE(received, nullptr);
  EXPECT_EQ(received->chunk, chunk);
  EXPECT_EQ(received->bytes, chunk_bytes);  // what the journal keeps
  EXPECT_GT(received->received_utime, 0);
  const std::optional<Inbound> second = dut.Pop(1000);
  ASSERT_TRUE(second.has_value());
  EXPECT_EQ(std::get<EpisodeSummary>(*second).length, 50);
  EXPECT_FALSE(dut.Pop(50).has_value());

  const InboxCounters counters = dut.counters();
  EXPECT_EQ(counters.received, 2);
  EXPECT_EQ(counters.unattributed.count(t::RejectReason::kForeignRun), 1);
  EXPECT_EQ(counters.unattributed.count(t::RejectReason::kFingerprint), 1);
  const auto blamed = counters.by_actor.find({1, 9});
  ASSERT_NE(blamed, counters.by_actor.end());
  EXPECT_EQ(blamed->second.count(t::RejectReason::kDimensions), 1);
  EXPECT_FALSE(dut.last_rejection().empty());
  EXPECT_TRUE(dut.thread_error().empty());
  dut.Stop();
}

TEST_F(InboxTest, AFullQueueCountsWhatItDropsAndStopReturnsPromptly) {
  Inbox dut(learner_side_.get(), config_.run.run_id, Dims(), 16);
  dut.Start();
  for (int i = 0; i < 40; ++i) {
    Send(t::Stream::kTransitions, t::Encode(testing::ChunkFor(config_, 0, 7, i)));
  }
  const auto deadline = Clock::now() + std::chrono::seconds(5);
  while (Clock::now() < deadline) {
    const InboxCounters c = dut.counters();
    if (c.received + c.overflow >= 40) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const InboxCounters counters = dut.counters();
  EXPECT_EQ(dut.pending(), 16u);
  EXPECT_EQ(counters.overflow, 40 - 16);
  EXPECT_EQ(counters.received + counters.overflow, 40);
  // the oldest are kept: the queue holds sequence numbers 0 … 15
  const std::optional<Inbound> oldest = dut.Pop(100);
  ASSERT_TRUE(oldest.has_value());
  EXPECT_EQ(std::get<ReceivedChunk>(*oldest).chunk.seq, 0);
  const auto before = Clock::now();
  dut.Stop();
  EXPECT_LT(Clock::now() - before, std::chrono::seconds(1));
}

}  // namespace
}  // namespace cher::learner
