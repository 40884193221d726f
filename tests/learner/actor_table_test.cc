// Tests learner/actor_table.cc: the learner's view of its actors' chunk streams, from synthetic
// chunks and heartbeats, without a process or LCM.
#include "learner/actor_table.h"

#include <gtest/gtest.h>

#include "tests/learner/test_chunk.h"

namespace cher::learner {
namespace {

class ActorTableTest : public ::testing::Test {
 protected:
  TransitionChunk Chunk(int32_t actor, int64_t incarnation, int64_t seq,
                        int64_t actor_steps = 0) const {
    return testing::ChunkFor(config_, actor, incarnation, seq, actor_steps);
  }
  ChunkVerdict Offer(const TransitionChunk& chunk) {
    line_.clear();
    return dut_.OnChunk(chunk, /*newest_version=*/3, &line_);
  }
  // a heartbeat of a training actor of this run's config
  Heartbeat ActorHeartbeat(int32_t actor, int64_t incarnation) const {
    Heartbeat heartbeat;
    heartbeat.role = "actor";
    heartbeat.actor_id = actor;
    heartbeat.incarnation = incarnation;
    heartbeat.env_name = config_.run.env;
    heartbeat.config_hash = hash_;
    const rl::TaskShape shape = config::TaskOf(config_).shape;
    heartbeat.obs_dim = shape.obs_dim;
    heartbeat.context_dim = shape.context_dim;
    heartbeat.goal_dim = shape.goal_dim;
    heartbeat.action_dim = shape.action_dim;
    return heartbeat;
  }
  // the transport.csv row of (actor, incarnation): column name → cell
  std::map<std::string, std::string> RowOf(int32_t actor, int64_t incarnation) const {
    const std::vector<std::string> columns = ActorTable::Columns();
    for (const auto& row : dut_.Rows(InboxCounters{})) {
      if (row[0] != std::to_string(actor) || row[1] != std::to_string(incarnation)) continue;
      std::map<std::string, std::string> cells;
      for (size_t i = 0; i < columns.size(); ++i) cells[columns[i]] = row[i];
      return cells;
    }
    ADD_FAILURE() << "no row for actor " << actor << " incarnation " << incarnation;
    return {};
  }

  const config::RunConfig config_ = testing::PointTaskConfig();
  const int64_t hash_ = config::ConfigHash(config_);
  ActorTable dut_{config_, hash_};
  std::string line_;
};

TEST_F(ActorTableTest, GapsAreLostUntilTheirChunkComesLateAndRepeatsAreDuplicates) {
  EXPECT_EQ(Offer(Chunk(0, 7, 0)), ChunkVerdict::kIngest);
  EXPECT_EQ(Offer(Chunk(0, 7, 1)), ChunkVerdict::kIngest);
  EXPECT_EQ(Offer(Chunk(0, 7, 4)), ChunkVerdict::kIngest);  // 2 and 3 missing
  EXPECT_EQ(dut_.total_lost(), 2);
  EXPECT_EQ(Offer(Chunk(0, 7, 2)), ChunkVerdict::kLate);  // fills a gap, too late to ingest
  EXPECT_EQ(Offer(Chunk(0, 7, 1)), ChunkVerdict::kDuplicate);
  EXPECT_EQ(dut_.total_lost(), 1);
  const auto row = RowOf(0, 7);
  EXPECT_EQ(row.at("chunks"), "3");
  EXPECT_EQ(row.at("steps"), "30");
  EXPECT_EQ(row.at("lost"), "1");
  EXPECT_EQ(row.at("late"), "1");
  EXPECT_EQ(row.at("duplicates"), "1");
  EXPECT_EQ(row.at("staleness"), "2");  // version 1 acted, 3 was the newest
}

TEST_F(ActorTableTest, ARestartedActorIsANewStreamAndItsFormerIncarnationsChunksAreLate) {
  EXPECT_EQ(Offer(Chunk(1, 10, 0)), ChunkVerdict::kIngest);
  EXPECT_EQ(Offer(Chunk(1, 11, 0)), ChunkVerdict::kIngest);
  EXPECT_NE(line_.find("actor 1 restarted: incarnation 10 -> 11"), std::string::npos) << line_;
  EXPECT_EQ(dut_.restarts(), 1);
  EXPECT_EQ(Offer(Chunk(1, 10, 1)), ChunkVerdict::kLate);
  EXPECT_EQ(RowOf(1, 10).at("late"), "1");
  // CONTROL names the current incarnation only
  Control control;
  dut_.FillControl(500, &control);
  ASSERT_EQ(control.actor_ids.size(), 1u);
  EXPECT_EQ(control.actor_incarnations[0], 11);
}

TEST_F(ActorTableTest, CreditIsTheActorsStepsAtItsLatestChunkPlusTheWindow) {
  Heartbeat heartbeat = ActorHeartbeat(2, 20);
  heartbeat.steps = 40;  // a resumed learner hears the actor's own counter first
  EXPECT_FALSE(dut_.OnHeartbeat(heartbeat).has_value());
  Control control;
  dut_.FillControl(500, &control);
  ASSERT_EQ(control.credit_steps.size(), 1u);
  EXPECT_EQ(control.credit_steps[0], 540);
  EXPECT_EQ(Offer(Chunk(2, 20, 0, /*actor_steps=*/100)), ChunkVerdict::kIngest);
  dut_.FillControl(500, &control);
  EXPECT_EQ(control.credit_steps[0], 100 + 10 + 500);
  EXPECT_EQ(control.actor_ingested_steps[0], 10);
}

// An actor whose whole credit window was lost waits at its limit and only heartbeats come: once
// it says it acted past the last chunk heard, nothing of it waits in the inbox and its last chunk
// is 5 s old, its credit restarts from its own counter; the lost chunks are counted when the next
// one arrives. Not while the inbox holds chunks (the learner is behind), nor sooner.
TEST_F(ActorTableTest, ACreditWindowLostWholeIsGivenUpAndTheActorMovesOn) {
  constexpr int64_t kT0 = 1'700'000'000'000'000;
  Heartbeat heartbeat = ActorHeartbeat(3, 30);
  // chunks 0 and 1 (10 steps each) ingested; 2–5 lost; the actor stopped at 20 + 40 = 60
  ASSERT_EQ(dut_.OnChunk(Chunk(3, 30, 0, 0), 3, &line_, kT0), ChunkVerdict::kIngest);
  ASSERT_EQ(dut_.OnChunk(Chunk(3, 30, 1, 10), 3, &line_, kT0), ChunkVerdict::kIngest);
  heartbeat.steps = 60;
  auto credit = [&] {
    Control control;
    dut_.FillControl(40, &control);
    return control.credit_steps.at(0);
  };
  ASSERT_EQ(credit(), 20 + 40);
  dut_.OnHeartbeat(heartbeat, kT0 + 2'000'000);
  EXPECT_EQ(credit(), 60) << "given up too soon";
  dut_.OnHeartbeat(heartbeat, kT0 + 6'000'000);
  EXPECT_EQ(credit(), 60 + 40);
  // it goes on: chunk 6 (steps 60–70) is ingested and 2–5 are counted lost
  EXPECT_EQ(dut_.OnChunk(Chunk(3, 30, 6, 60), 3, &line_, kT0 + 6'100'000), ChunkVerdict::kIngest);
  EXPECT_EQ(RowOf(3, 30).at("lost"), "4");
  EXPECT_EQ(credit(), 70 + 40);
}

TEST_F(ActorTableTest, AnActorOfAnotherConfigIsRejectedNamingTheDifference) {
  TransitionChunk chunk = Chunk(3, 30, 0);
  chunk.obs_dim += 1;
  EXPECT_EQ(Offer(chunk), ChunkVerdict::kRejected);
  EXPECT_NE(line_.find("obs_dim"), std::string::npos) << line_;
  EXPECT_EQ(Offer(Chunk(3, 30, 1)), ChunkVerdict::kRejected);  // rejected stays rejected
  Control control;
  dut_.FillControl(500, &control);
  ASSERT_EQ(control.credit_steps.size(), 1u);
  EXPECT_EQ(control.credit_steps[0], -1);
  EXPECT_EQ(RowOf(3, 30).at("rejected_config"), "2");
}

TEST_F(ActorTableTest, EachStreamKeepsTheHostItsHeartbeatsNameAndWhenItWasLastHeard) {
  // times on the learner's clock, µs since the Unix epoch
  constexpr int64_t kT0 = 1'700'000'000'000'000;
  Heartbeat heartbeat = ActorHeartbeat(5, 50);
  heartbeat.hostname = "actor-host-a";
  EXPECT_FALSE(dut_.OnHeartbeat(heartbeat, kT0 + 500'000).has_value());
  EXPECT_EQ(RowOf(5, 50).at("host"), "actor-host-a");
  EXPECT_EQ(RowOf(5, 50).at("last_heard_s"), "1700000000.500");
  // a chunk is hearing it too; a heartbeat handled after, sent before, moves nothing back
  EXPECT_EQ(dut_.OnChunk(Chunk(5, 50, 0), 3, &line_, kT0 + 3'250'000), ChunkVerdict::kIngest);
  EXPECT_FALSE(dut_.OnHeartbeat(heartbeat, kT0 + 2'000'000).has_value());
  EXPECT_EQ(RowOf(5, 50).at("last_heard_s"), "1700000003.250");
  // an actor whose heartbeat has not come yet: no host, but heard
  EXPECT_EQ(dut_.OnChunk(Chunk(6, 60, 0), 3, &line_, kT0 + 4'000'000), ChunkVerdict::kIngest);
  EXPECT_EQ(RowOf(6, 60).at("host"), "");
  EXPECT_EQ(RowOf(6, 60).at("last_heard_s"), "1700000004.000");
  // its heartbeat names its host; its restart is a stream of its own, and the retired
  // incarnation's late chunk is still when it was last heard
  heartbeat.actor_id = 6;
  heartbeat.incarnation = 61;
  heartbeat.hostname = "actor-host-b";
  EXPECT_TRUE(dut_.OnHeartbeat(heartbeat, kT0 + 5'000'000).has_value());  // the restart's line
  EXPECT_EQ(dut_.OnChunk(Chunk(6, 60, 1), 3, &line_, kT0 + 6'000'000), ChunkVerdict::kLate);
  EXPECT_EQ(RowOf(6, 60).at("last_heard_s"), "1700000006.000");
  EXPECT_EQ(RowOf(6, 61).at("host"), "actor-host-b");
  EXPECT_EQ(RowOf(6, 61).at("last_heard_s"), "1700000005.000");

  // the unattributed row is the learner's: its host and the time of the rows; an actor only
  // the inbox's rejections name has neither
  InboxCounters inbox;
  inbox.by_actor[{7, 70}].Add(transport::RejectReason::kTruncated);
  const std::vector<std::string> columns = ActorTable::Columns();
  ASSERT_GE(columns.size(), 2u);
  EXPECT_EQ(columns[columns.size() - 2], "host");
  EXPECT_EQ(columns.back(), "last_heard_s");
  const auto rows = dut_.Rows(inbox, kT0 + 9'001'000);
  ASSERT_EQ(rows.size(), 5u);
  for (const auto& row : rows) ASSERT_EQ(row.size(), columns.size());
  EXPECT_EQ(rows[3][0], "7");
  EXPECT_EQ(rows[3][columns.size() - 2], "");
  EXPECT_EQ(rows[3].back(), "");
  EXPECT_EQ(rows[4][0], "unattributed");
  EXPECT_EQ(rows[4][columns.size() - 2], HostName());
  EXPECT_EQ(rows[4].back(), "1700000009.001");
}

TEST_F(ActorTableTest, AResumedLearnerCountsNoLossBeforeTheFirstChunkItHears) {
  dut_.JoinStreamsMidway();
  EXPECT_EQ(Offer(Chunk(4, 40, 57)), ChunkVerdict::kIngest);
  EXPECT_EQ(Offer(Chunk(4, 40, 59)), ChunkVerdict::kIngest);
  EXPECT_EQ(dut_.total_lost(), 1);  // 58 only
}

}  // namespace
}  // namespace cher::learner
