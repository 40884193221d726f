// Tests coordinator/run_setup.cc.
#include "coordinator/run_setup.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "common/util/check.h"
#include "tests/coordinator/test_support.h"

namespace cher::coordinator {
namespace {

namespace fs = std::filesystem;
using testing::PointSpec;
using testing::TempDir;
using testing::WriteFile;

const std::string kConfigs = CHER_SOURCE_DIR "/configs";

// expects the request to be rejected with a message holding every part
void ExpectRejected(const TrainRequest& request, std::initializer_list<std::string> parts) {
  try {
    ResolveTrainConfig(request, kConfigs, PointSpec);
    FAIL() << "accepted";
  } catch (const Error& e) {
    for (const std::string& part : parts) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "'" << e.what() << "' lacks '" << part << "'";
    }
  }
}

TEST(RunSetupTest, ShippedConfigThenFlagsThenSets) {
  TrainRequest request;
  request.env = "point-maze";
  request.algo = "cher";
  request.seed = 7;
  request.steps = 1234;
  request.actors = 3;
  request.sets = {"eval.episodes=4", "learner.log_interval_s=0.5", "algo.worker.hidden=[32, 32]"};
  const config::RunConfig dut = ResolveTrainConfig(request, kConfigs, PointSpec);
  EXPECT_EQ(dut.run.env, "point-maze");
  EXPECT_EQ(dut.run.seed, 7u);
  EXPECT_EQ(dut.run.steps, 1234);
  EXPECT_EQ(dut.run.actors, 3);
  EXPECT_EQ(dut.exploration.random_steps, 2000);  // from configs/point-maze-cher.toml
  EXPECT_EQ(dut.eval.every_steps, 5000);          // from configs/point-maze-cher.toml
  EXPECT_EQ(dut.eval.episodes, 4);                // --set beats the shipped 10
  EXPECT_EQ(dut.learner.log_interval_s, 0.5);
  EXPECT_EQ(dut.algo.worker.hidden, (std::vector<int>{32, 32}));
  EXPECT_EQ(dut.task.name, "point-maze");  // [task] filled from the environment
  EXPECT_EQ(dut.algo.lambda, dut.task.default_lambda);
}

TEST(RunSetupTest, ConfigFileLayerSitsBetweenShippedAndFlags) {
  TempDir dir;
  const fs::path file = dir.path() / "mine.toml";
  WriteFile(file, "[run]\nalgo = \"hrl\"\nsteps = 500\n[eval]\nepisodes = 3\n");
  TrainRequest request;
  request.config_file = file.string();
  request.steps = 900;
  const config::RunConfig dut = ResolveTrainConfig(request, kConfigs, PointSpec);
  EXPECT_EQ(dut.run.algo, "hrl");  // the file chose configs/point-maze-hrl.toml
  EXPECT_EQ(dut.algo.lambda, 0.0);
  EXPECT_EQ(dut.run.steps, 900);  // the flag beats the file
  EXPECT_EQ(dut.eval.episodes, 3);
  EXPECT_EQ(dut.eval.every_steps, 5000);
}

TEST(RunSetupTest, UnknownKeyAndWrongTypeNameKeyAndFile) {
  TempDir dir;
  const fs::path file = dir.path() / "bad.toml";
  WriteFile(file, "[algo]\nlamda = 0.1\n");
  TrainRequest request;
  request.config_file = file.string();
  ExpectRejected(request, {file.string(), "algo.lamda", "unknown key"});

  WriteFile(file, "[run]\nsteps = \"many\"\n");
  ExpectRejected(request, {file.string(), "run.steps", "must be an integer"});

  TrainRequest set;
  set.sets = {"eval.epsiodes=3"};
  ExpectRejected(set, {"--set", "eval.epsiodes"});
  set.sets = {"eval.episodes=many"};
  ExpectRejected(set, {"--set", "eval.episodes", "integer"});
}

TEST(RunSetupTest, LambdaAndDeltaBothSetAreRejected) {
  TempDir dir;
  const fs::path file = dir.path() / "both.toml";
  WriteFile(file, "[algo]\nlambda = 0.1\ndelta = -3.0\n");
  TrainRequest in_file;
  in_file.config_file = file.string();
  ExpectRejected(in_file, {file.string(), "algo.lambda", "algo.delta", "both"});

  TrainRequest flags;
  flags.lambda = 0.1;
  flags.delta = -3.0;
  ExpectRejected(flags, {"--lambda", "--delta", "both"});

  TrainRequest sets;
  sets.sets = {"algo.lambda=0.1", "algo.delta=-3.0"};
  ExpectRejected(sets, {"--set", "both"});
}

TEST(RunSetupTest, DeltaFlagReplacesALambdaBelow) {
  TempDir dir;
  const fs::path file = dir.path() / "fixed.toml";
  WriteFile(file, "[algo]\nlambda = 0.1\n");
  TrainRequest request;
  request.config_file = file.string();
  request.delta = -4.0;
  const config::RunConfig dut = ResolveTrainConfig(request, kConfigs, PointSpec);
  ASSERT_TRUE(dut.algo.delta.has_value());
  EXPECT_EQ(*dut.algo.delta, -4.0);
  EXPECT_FALSE(dut.lambda_set);
}

TEST(RunSetupTest, UnknownEnvironmentOrAlgorithmIsNamed) {
  TrainRequest env;
  env.env = "moon-maze";
  ExpectRejected(env, {"moon-maze", "no shipped configuration", "point-maze-cher"});
  TrainRequest algo;
  algo.algo = "sac";
  ExpectRejected(algo, {"sac", "no shipped configuration"});
}

TEST(RunSetupTest, EveryShippedConfigParses) {
  int files = 0;
  for (const std::string env :
       {"point-maze", "ant-maze", "ant-four-rooms", "ant-gather", "ring", "highway"}) {
    for (const std::string algo : {"td3", "hrl", "cher", "hiro", "hac"}) {
      TrainRequest request;
      request.env = env;
      request.algo = algo;
      const config::RunConfig dut = ResolveTrainConfig(request, kConfigs, PointSpec);
      EXPECT_EQ(dut.run.env, env);
      EXPECT_EQ(dut.run.algo, algo);
      ++files;
    }
  }
  EXPECT_EQ(files, 30);
}

// a progress.csv whose q_worker over the last 10 % of steps averages to a known value
void WriteHrlRun(const fs::path& run, uint64_t seed, double late_q) {
  fs::create_directories(run);
  WriteFile(run / "config.toml",
            "[run]\nenv = \"ant-gather\"\nalgo = \"hrl\"\nseed = " + std::to_string(seed) + "\n");
  WriteFile(run / "progress.csv", "steps,q_worker\n1000,-50\n5000,-30\n8900,-20\n9000," +
                                      std::to_string(late_q - 1) + "\n9500," +
                                      std::to_string(late_q) + "\n10000," +
                                      std::to_string(late_q + 1) + "\n");
}

TEST(RunSetupTest, ReferenceJAveragesTheLastTenthOverSeeds) {
  TempDir dir;
  WriteHrlRun(dir.path() / "ant-gather-hrl-s0-aaaaaa", 0, -10.0);
  WriteHrlRun(dir.path() / "ant-gather-hrl-s1-bbbbbb", 1, -14.0);
  // rows at steps >= 9000 count: (-11 - 10 - 9) / 3 = -10 and -14: J = -12
  EXPECT_NEAR(*FinalQWorker((dir.path() / "ant-gather-hrl-s0-aaaaaa" / "progress.csv").string()),
              -10.0, 1e-9);
  EXPECT_NEAR(ReferenceJ(dir.str(), "ant-gather"), -12.0, 1e-9);
  EXPECT_THROW(ReferenceJ(dir.str(), "ant-maze"), Error);  // no hrl run of that env

  TrainRequest request;
  request.env = "ant-gather";
  request.algo = "cher";
  request.coop_ratio = 0.75;
  request.reference = dir.str();
  const config::RunConfig dut = ResolveTrainConfig(request, kConfigs, PointSpec);
  ASSERT_TRUE(dut.algo.delta.has_value());
  EXPECT_NEAR(*dut.algo.delta, 0.25 * -12.0, 1e-9);  // δ = (1 − ρ)·J
  EXPECT_NEAR(*dut.cooperation.coop_ratio, 0.75, 1e-12);
  EXPECT_NEAR(*dut.cooperation.reference_j, -12.0, 1e-9);
  EXPECT_EQ(dut.cooperation.reference, dir.str());
}

}  // namespace
}  // namespace cher::coordinator
