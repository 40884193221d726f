// Tests common/rl/replay.cc.
#include "common/rl/replay.h"

#include <cmath>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "support/point_task.h"
#include "tests/common/rl/test_chunks.h"

namespace cher::rl {
using support::PointTask;
namespace {

using testing::PointChunks;

HierarchicalReplay MakeReplay(int64_t capacity = 10000, WorkerSampling sampling = {}) {
  PointTask env;
  const TaskSpec task = TaskFromSpec(env.spec(), Algo::kCher);
  return HierarchicalReplay(task.shape, task.goals, 10, capacity, 0.5, sampling);
}

TEST(ReplayTest, WholePeriodsFromOneActor) {
  HierarchicalReplay dut = MakeReplay();
  // 3 chunks of 25 steps: 75 steps = 7 full periods and one open period of 5
  for (const auto& chunk : PointChunks(3, 25, 0, 1, true, 1)) {
    ASSERT_EQ(dut.Ingest(chunk), IngestStatus::kAccepted);
  }
  EXPECT_EQ(dut.size_periods(), 7);
  EXPECT_EQ(dut.size_transitions(), 70);
  EXPECT_EQ(dut.counters().steps, 75);
}

TEST(ReplayTest, EpisodeEndClosesPeriod) {
  HierarchicalReplay dut = MakeReplay();
  // PointTask episodes last 50 steps: 2 episodes in 100 steps = 10 periods, nothing open
  for (const auto& chunk : PointChunks(4, 25, 0, 1, true, 2)) dut.Ingest(chunk);
  EXPECT_EQ(dut.size_periods(), 10);
  EXPECT_EQ(dut.size_transitions(), 100);
}

TEST(ReplayTest, InterleavedActorsAreKeptApart) {
  HierarchicalReplay dut = MakeReplay();
  const auto a = PointChunks(4, 15, 0, 100, true, 3);
  const auto b = PointChunks(4, 15, 1, 200, true, 4);
  for (int i = 0; i < 4; ++i) {
    dut.Ingest(a[i]);
    dut.Ingest(b[i]);
  }
  // each actor: 60 steps = 6 periods (an episode lasts 50: periods of 10 end exactly at 50)
  EXPECT_EQ(dut.size_periods(), 12);
  EXPECT_EQ(dut.counters().lost_chunks, 0);
  // every stored worker transition is a real step: next obs within one step of obs
  Rng rng(5);
  WorkerBatch batch;
  dut.SampleWorker(256, rng, &batch);
  for (int j = 0; j < 256; ++j) {
    const float dx = batch.next_state(0, j) - batch.state(0, j);
    const float dy = batch.next_state(1, j) - batch.state(1, j);
    EXPECT_LE(std::hypot(dx, dy), 0.1f * std::sqrt(2.f) + 1e-5f) << "stitched transition";
  }
}

TEST(ReplayTest, GapCutsOpenPeriodAndNeverStitches) {
  HierarchicalReplay dut = MakeReplay();
  const auto chunks = PointChunks(3, 15, 0, 1, true, 6);
  dut.Ingest(chunks[0]);  // steps 0..14: one period + 5 open
  dut.Ingest(chunks[2]);  // steps 30..44: seq gap of 1
  EXPECT_EQ(dut.counters().lost_chunks, 1);
  // the 5 open steps are dropped; chunk 2 starts at step 30, a period start: 1 full period
  // (30..39) and 5 open steps
  EXPECT_EQ(dut.size_periods(), 2);
  EXPECT_EQ(dut.size_transitions(), 20);
  EXPECT_EQ(dut.counters().steps_dropped, 5);
}

TEST(ReplayTest, MidPeriodStartIsDroppedUntilNextPeriod) {
  HierarchicalReplay dut = MakeReplay();
  const auto chunks = PointChunks(2, 15, 0, 1, true, 7);
  // the stream starts with chunk 1 (steps 15..29): steps 15..19 lack their period start
  TransitionChunk late = chunks[1];
  late.seq = 0;
  dut.Ingest(late);
  EXPECT_EQ(dut.counters().steps_dropped, 5);
  EXPECT_EQ(dut.size_periods(), 1);  // 20..29
}

TEST(ReplayTest, RestartAndDuplicatesAreCounted) {
  HierarchicalReplay dut = MakeReplay();
  const auto first = PointChunks(2, 15, 0, 1, true, 8);
  dut.Ingest(first[0]);
  EXPECT_EQ(dut.Ingest(first[0]), IngestStatus::kDuplicateOrLate);
  EXPECT_EQ(dut.counters().duplicate_or_late, 1);
  // a new incarnation of actor 0 starts at seq 0: accepted, open period dropped
  const auto second = PointChunks(1, 15, 0, 2, true, 9);
  EXPECT_EQ(dut.Ingest(second[0]), IngestStatus::kAccepted);
  EXPECT_EQ(dut.counters().restarts, 1);
  EXPECT_EQ(dut.counters().steps_dropped, 5);
  EXPECT_EQ(dut.size_periods(), 2);
}

TEST(ReplayTest, RejectsWrongDimensionsAndNonFinite) {
  HierarchicalReplay dut = MakeReplay();
  auto chunk = PointChunks(1, 10, 0, 1, true, 10)[0];
  TransitionChunk wrong = chunk;
  wrong.obs_dim = 3;
  EXPECT_EQ(dut.Ingest(wrong), IngestStatus::kRejectedDimensions);
  TransitionChunk short_array = chunk;
  short_array.action.pop_back();
  EXPECT_EQ(dut.Ingest(short_array), IngestStatus::kRejectedDimensions);
  TransitionChunk nan = chunk;
  nan.reward[3] = std::nanf("");
  EXPECT_EQ(dut.Ingest(nan), IngestStatus::kRejectedNonFinite);
  TransitionChunk inf = chunk;
  inf.next_obs[0] = INFINITY;
  EXPECT_EQ(dut.Ingest(inf), IngestStatus::kRejectedNonFinite);
  EXPECT_EQ(dut.counters().rejected_dimensions, 2);
  EXPECT_EQ(dut.counters().rejected_non_finite, 2);
  EXPECT_EQ(dut.size_transitions(), 0);
  EXPECT_EQ(dut.Ingest(chunk), IngestStatus::kAccepted);
}

// How often each stored step (keyed by its observation) is drawn in 20 000 worker samples of 10
// full periods, and the observations of the periods' last steps.
struct Draws {
  std::map<std::pair<float, float>, int> count;
  std::set<std::pair<float, float>> period_ends;
};
Draws DrawWorkerSteps(WorkerSampling sampling) {
  HierarchicalReplay dut = MakeReplay(100, sampling);  // 10 periods; older ones are overwritten
  const auto chunks = PointChunks(20, 10, 0, 1, true, 11);
  for (const auto& chunk : chunks) dut.Ingest(chunk);
  EXPECT_EQ(dut.size_periods(), 10);
  EXPECT_EQ(dut.size_transitions(), 100);
  Draws draws;
  for (const auto& chunk : chunks) draws.period_ends.insert({chunk.obs[18], chunk.obs[19]});
  Rng rng(12);
  WorkerBatch batch;
  for (int round = 0; round < 200; ++round) {
    dut.SampleWorker(100, rng, &batch);
    for (int j = 0; j < 100; ++j) ++draws.count[{batch.state(0, j), batch.state(1, j)}];
  }
  return draws;
}

TEST(ReplayTest, SamplingIsUniformOverStoredSteps) {
  const Draws draws = DrawWorkerSteps({.samples_period_end = true});
  // 100 stored steps, 20 000 draws: each about 200 times
  EXPECT_EQ(draws.count.size(), 100u);
  for (const auto& [key, count] : draws.count) {
    EXPECT_GT(count, 130);
    EXPECT_LT(count, 270);
  }
}

TEST(ReplayTest, TheAuthorsSamplerNeverDrawsAPeriodsLastStep) {
  const Draws draws = DrawWorkerSteps({});
  // 9 steps of each of the 10 periods, 20 000 draws: each about 222 times, the 10th never
  EXPECT_EQ(draws.count.size(), 90u);
  for (const auto& [key, count] : draws.count) {
    EXPECT_EQ(draws.period_ends.count(key), 0u) << "a period's last step was drawn";
    EXPECT_GT(count, 150);
    EXPECT_LT(count, 300);
  }
}

TEST(ReplayTest, WorkerBatchCarriesGoalAndIntrinsicReward) {
  HierarchicalReplay dut = MakeReplay();
  for (const auto& chunk : PointChunks(2, 20, 0, 1, true, 13)) dut.Ingest(chunk);
  Rng rng(14);
  WorkerBatch b;
  dut.SampleWorker(64, rng, &b);
  PointTask env;
  const GoalSpace goals = GoalSpace::FromSpec(env.spec());
  for (int j = 0; j < 64; ++j) {
    const float* s = b.state.col(j).data();
    const float* g = s + 2;
    const float* s_next = b.next_state.col(j).data();
    // next goal = h(s, g, s') = s + g − s'
    EXPECT_FLOAT_EQ(s_next[2], s[0] + g[0] - s_next[0]);
    EXPECT_FLOAT_EQ(s_next[3], s[1] + g[1] - s_next[1]);
    EXPECT_FLOAT_EQ(b.reward(0, j), goals.IntrinsicReward(s, g, s_next));
    EXPECT_EQ(b.not_done(0, j), 1.f);  // PointTask only truncates
  }
}

TEST(ReplayTest, ManagerBatchSumsScaledRewards) {
  HierarchicalReplay dut = MakeReplay();
  const auto chunks = PointChunks(1, 10, 0, 1, true, 15);
  dut.Ingest(chunks[0]);
  ASSERT_EQ(dut.size_periods(), 1);
  Rng rng(16);
  ManagerBatch b;
  dut.SampleManager(4, rng, &b);
  double sum = 0;
  for (float r : chunks[0].reward) sum += r;
  for (int j = 0; j < 4; ++j) {
    EXPECT_FLOAT_EQ(b.reward(0, j), static_cast<float>(0.5 * sum));
    EXPECT_EQ(b.goal(0, j), chunks[0].goal[0]);
    EXPECT_EQ(b.state(2, j), chunks[0].context[0]);            // context after obs
    EXPECT_EQ(b.next_state(0, j), chunks[0].next_obs[9 * 2]);  // after the last step
  }
}

}  // namespace
}  // namespace cher::rl
