// Tests learner/eval_schedule.cc and common/rl/eval_grid.h: the steps a run is evaluated at, the
// block of episodes each plays, and the policies owed until their evaluation is recorded.
#include "learner/eval_schedule.h"

#include <sstream>

#include <gtest/gtest.h>

#include "common/util/check.h"

namespace cher::learner {
namespace {

WeightsVersion Policy(int64_t version) {
  WeightsVersion w;
  w.version = version;
  w.net_names = {"worker_actor"};
  w.net_params = {{static_cast<float>(version), 0.5f}};
  return w;
}

TEST(EvalGridTest, EveryStepsThenTheFinalStepEachWithABlockOfItsOwn) {
  const rl::EvalGrid dut{5000, 12000};
  EXPECT_EQ(dut.NextAfter(0), 5000);
  EXPECT_EQ(dut.NextAfter(4999), 5000);
  EXPECT_EQ(dut.NextAfter(5000), 10000);
  EXPECT_EQ(dut.NextAfter(10000), 12000);  // the final step, between two grid steps
  EXPECT_TRUE(dut.Contains(5000));
  EXPECT_TRUE(dut.Contains(12000));
  EXPECT_FALSE(dut.Contains(6500));
  EXPECT_FALSE(dut.Contains(15000));  // past the run
  EXPECT_FALSE(dut.Contains(0));
  // blocks 0, 1 for 5000, 10000; the final step takes the next one, never one already played
  EXPECT_EQ(dut.Block(5000), 0);
  EXPECT_EQ(dut.Block(10000), 1);
  EXPECT_EQ(dut.Block(12000), 2);
  // a budget on the grid: its last step is the final one
  const rl::EvalGrid even{5000, 10000};
  EXPECT_EQ(even.NextAfter(5000), 10000);
  EXPECT_EQ(even.Block(10000), 1);
}

TEST(EvalScheduleTest, OwesEachGridStepOncePassedUntilItIsRecordedOldestFirst) {
  EvalSchedule dut(rl::EvalGrid{5000, 12000});
  EXPECT_FALSE(dut.Due(4950));
  EXPECT_EQ(dut.Oldest(), nullptr);
  ASSERT_TRUE(dut.Due(5050));
  EXPECT_EQ(dut.Take(Policy(7)), 5000);
  EXPECT_FALSE(dut.Due(5100));
  ASSERT_TRUE(dut.Due(10000));
  EXPECT_EQ(dut.Take(Policy(9)), 10000);
  ASSERT_NE(dut.Oldest(), nullptr);
  EXPECT_EQ(dut.Oldest()->learner_steps, 5000);  // the grid step, not where the chunk ended
  EXPECT_EQ(dut.Oldest()->version, 7);
  dut.Recorded(5000);
  EXPECT_EQ(dut.Oldest()->version, 9);
  EXPECT_FALSE(dut.Complete());
  ASSERT_TRUE(dut.Due(12050));
  EXPECT_EQ(dut.Take(Policy(11)), 12000);
  EXPECT_FALSE(dut.Due(20000));  // nothing after the final step
  dut.DropRecorded({10000, 12000});
  EXPECT_TRUE(dut.Complete());
}

TEST(EvalScheduleTest, SavedAndLoadedItOwesTheSamePolicies) {
  EvalSchedule saved(rl::EvalGrid{5000, 12000});
  saved.Take(Policy(7));
  saved.Take(Policy(9));
  saved.Recorded(5000);
  std::stringstream bytes;
  BinaryWriter writer(&bytes);
  saved.Save(writer);
  EvalSchedule dut(rl::EvalGrid{5000, 12000});
  BinaryReader reader(&bytes);
  dut.Load(reader);
  EXPECT_EQ(dut.next_step(), 12000);
  ASSERT_EQ(dut.pending(), 1u);
  EXPECT_EQ(*dut.Oldest(), *saved.Oldest());
  // a schedule of another grid is refused, naming both
  std::stringstream again(bytes.str());
  BinaryReader other_reader(&again);
  EvalSchedule other(rl::EvalGrid{1000, 12000});
  try {
    other.Load(other_reader);
    FAIL() << "a schedule of another grid was loaded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("every 5000 steps of 12000"), std::string::npos)
        << e.what();
  }
}

TEST(EvalScheduleTest, StartingAfterAStepOwesNothingBeforeIt) {
  EvalSchedule dut(rl::EvalGrid{5000, 12000});
  dut.Take(Policy(7));
  dut.StartAfter(7300);
  EXPECT_EQ(dut.pending(), 0u);
  EXPECT_EQ(dut.next_step(), 10000);
  EXPECT_FALSE(dut.Complete());
  dut.StartAfter(12000);
  EXPECT_TRUE(dut.Complete());
}

}  // namespace
}  // namespace cher::learner
