// Tests learner/run_files.cc: the columns of eval.csv and episodes.csv for each kind of task
// (appending and superseding rows: tests/common/util/csv_test.cc).
#include "learner/run_files.h"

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

}  // namespace
}  // namespace cher::learner
