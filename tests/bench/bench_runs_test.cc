// Tests bench/bench_runs.cc and bench/child_process.cc: the rates the multi-process suites read
// from a run directory, and the child processes they start.
#include "bench/bench_runs.h"

#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "bench/child_process.h"
#include "common/util/check.h"

namespace cher::bench {
namespace {

namespace fs = std::filesystem;

void Write(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

// steps, updates and wall time as a learner logs them; the final evaluation's rows repeat the
// budget's step count later
constexpr char kProgress[] =
    "steps,updates_worker,wall_s\n"
    "500,0,0.5\n"
    "2000,1000,2.0\n"
    "4000,3000,4.5\n"
    "5950,4950,6.0\n"
    "6000,5000,6.5\n"
    "6000,5000,9.0\n";

TEST(BenchRunsTest, WholeRunIsTimedFromTheLearnersStartToTheLastRowBelowTheBudget) {
  ScratchDir dir;
  Write(dir.path() / "progress.csv", kProgress);
  // not to the budget's first row (6.5 s): it may come after the final checkpoint
  const RunRates dut = WholeRunRates(dir.path(), 6000);
  EXPECT_DOUBLE_EQ(dut.steps_per_s, 5950 / 6.0);
  EXPECT_DOUBLE_EQ(dut.updates_per_s, 4950 / 6.0);
}

TEST(BenchRunsTest, WindowRunsFromTheFractionToTheLastRowBelowTheBudget) {
  ScratchDir dir;
  Write(dir.path() / "progress.csv", kProgress);
  // from the first row at ≥ 1800 steps (2000 at 2.0 s) to the last below 6000 (5950 at 6.0 s)
  const RunRates dut = WindowRates(dir.path(), 6000, 0.3);
  EXPECT_DOUBLE_EQ(dut.steps_per_s, 3950 / 4.0);
  EXPECT_DOUBLE_EQ(dut.updates_per_s, 3950 / 4.0);
}

TEST(BenchRunsTest, TooFewRowsAreAnErrorNotAFigure) {
  ScratchDir dir;
  Write(dir.path() / "progress.csv", "steps,updates_worker,wall_s\n500,0,0.5\n");
  EXPECT_THROW(WholeRunRates(dir.path(), 6000), Error);  // never reached the budget
  EXPECT_THROW(WindowRates(dir.path(), 6000, 0.5), Error);
  // past the window's start but stopped before the budget: a run cut short, not its rate
  Write(dir.path() / "progress.csv", "steps,updates_worker,wall_s\n500,0,0.5\n4000,3000,4.5\n");
  EXPECT_THROW(WholeRunRates(dir.path(), 6000), Error);
  EXPECT_THROW(WindowRates(dir.path(), 6000, 0.05), Error);  // rows 500 to 4000 would give a rate
}

TEST(BenchRunsTest, ChunkCountsAddEveryActorRow) {
  ScratchDir dir;
  Write(dir.path() / "transport.csv",
        "actor,incarnation,chunks,steps,lost,duplicates,late,overflow\n"
        "0,11,100,5000,2,0,0,0\n"
        "1,12,50,2500,1,0,0,0\n"
        "unattributed,,0,0,0,0,0,3\n");
  const ChunkCounts dut = ChunkCountsOf(dir.path());
  EXPECT_EQ(dut.received, 150);
  EXPECT_EQ(dut.lost, 3);
}

TEST(BenchRunsTest, ScratchDirIsRemovedWithItsContents) {
  fs::path path;
  {
    ScratchDir dut;
    path = dut.path();
    Write(path / "file", "x");
    ASSERT_TRUE(fs::exists(path / "file"));
  }
  EXPECT_FALSE(fs::exists(path));
}

TEST(ChildProcessTest, ForkedChildTalksOverPipesAndReturnsItsExitCode) {
  ForkedChild dut([](int from_parent, int to_parent) {
    const std::string line = ReadLineFrom(from_parent);
    WriteAll(to_parent, "got " + line + "\n");
    return 7;
  });
  dut.Send("ping\n");
  EXPECT_EQ(dut.ReadLine(), "got ping");
  EXPECT_EQ(dut.ReadLine(), "");  // closed at exit
  EXPECT_EQ(dut.Wait(), 7);
}

}  // namespace
}  // namespace cher::bench
