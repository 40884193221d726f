// Tests learner/run_files.cc: the columns of eval.csv and episodes.csv for each kind of task.
#include "learner/run_files.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "common/envs/registry.h"

namespace cher::learner {
namespace {

using Columns = std::vector<std::string>;

TEST(RunFilesTest, TrafficEvaluationsHaveSpeedsAndInterventionsAndNoSuccess) {
  for (const char* env : {"ring", "highway"}) {
    const Columns dut = EvalColumns(envs::MakeEnvironment(env)->spec());
    EXPECT_EQ(dut,
              (Columns{"steps", "weights_version", "episodes", "average_return",
                       "episode_speed_mean_mps", "episode_speed_std_mps", "safety_interventions"}))
        << env;
  }
}

TEST(RunFilesTest, MazeEvaluationsHaveSuccessPerTargetAndGatherItsCatches) {
  EXPECT_EQ(EvalColumns(envs::MakeEnvironment("ant-maze")->spec()),
            (Columns{"steps", "weights_version", "episodes", "success_rate", "average_return",
                     "success_t0", "success_t1", "success_t2", "distance"}));
  EXPECT_EQ(EvalColumns(envs::MakeEnvironment("ant-gather")->spec()),
            (Columns{"steps", "weights_version", "episodes", "average_return", "apples", "bombs",
                     "fell"}));
}

TEST(RunFilesTest, AnOldRunsTaskKeepsItsEvalColumns) {
  // a run directory written before eval extras existed resolves its [task] without them and
  // with success: its eval.csv header is what it was, so a resumed learner can append to it
  envs::EnvSpec old = envs::MakeEnvironment("ring")->spec();
  old.has_success = true;
  old.eval_extras.clear();
  EXPECT_EQ(EvalColumns(old),
            (Columns{"steps", "weights_version", "episodes", "success_rate", "average_return"}));
}

TEST(RunFilesTest, EpisodeColumnsPutSuccessFirstAndTheRestAfter) {
  const Columns dut = EpisodeColumns(envs::MakeEnvironment("ant-gather")->spec());
  EXPECT_EQ(dut, (Columns{"actor", "incarnation", "steps", "return", "length", "success", "apples",
                          "bombs", "fell"}));
}

std::string Text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(RunFilesTest, SupersededRowsAreKeptOnceEvenWhenAKillRepeatsTheMove) {
  const std::string dir = ::testing::TempDir() + "/supersede-" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/progress.csv", side = dir + "/progress.superseded.csv";
  std::string before;
  {
    CsvTable table(path, {"steps", "value"});
    for (int s = 1000; s <= 5000; s += 1000) table.Row({std::to_string(s), "1.5"});
    table.Flush();
    before = Text(path);
    EXPECT_EQ(table.Supersede("steps", 3000, side), 2);
  }
  EXPECT_EQ(Text(path), "steps,value\n1000,1.5\n2000,1.5\n3000,1.5\n");
  EXPECT_EQ(Text(side), "steps,value\n4000,1.5\n5000,1.5\n");
  // a kill after the side file's append and before the rewrite: the main file still holds the
  // rows, and the next incarnation moves the same block again
  std::ofstream(path, std::ios::trunc) << before;
  {
    CsvTable table(path, {"steps", "value"});
    EXPECT_EQ(table.Supersede("steps", 3000, side), 2);
  }
  EXPECT_EQ(Text(side), "steps,value\n4000,1.5\n5000,1.5\n") << "no row twice";
  // a later resume that supersedes other rows appends them
  {
    CsvTable table(path, {"steps", "value"});
    table.Row({"4000", "2.5"});
    table.Flush();
    EXPECT_EQ(table.Supersede("steps", 3000, side), 1);
  }
  EXPECT_EQ(Text(side), "steps,value\n4000,1.5\n5000,1.5\n4000,2.5\n");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace cher::learner
