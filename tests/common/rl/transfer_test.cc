// Tests the frozen-worker transfer of common/rl/learner_core.cc (LoadTransferWorker and the
// transfer_worker config key): the worker stays bit-identical while a fresh manager trains, and a
// checkpoint of the wrong sizes is rejected naming both.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "common/envs/registry.h"
#include "common/rl/learner_core.h"
#include "support/point_task.h"
#include "tests/common/rl/test_chunks.h"

namespace cher::rl {
using support::PointTask;
namespace {

std::vector<float> Params(const nn::Mlp& net) {
  return std::vector<float>(net.params().data(), net.params().data() + net.num_params());
}

// Every network of a Td3 level, targets included, in one list.
std::vector<std::vector<float>> AllParams(Td3& level) {
  return {Params(level.actor()),          Params(level.critic1()),
          Params(level.critic2()),        Params(level.actor_target()),
          Params(level.critic1_target()), Params(level.critic2_target())};
}

// Feeds chunks one by one, running the updates each one makes due; returns the updates run.
int64_t Feed(LearnerCore* learner, const std::vector<TransitionChunk>& chunks) {
  int64_t updates = 0;
  for (const TransitionChunk& c : chunks) {
    EXPECT_EQ(learner->Ingest(c), IngestStatus::kAccepted);
    updates += learner->RunDueUpdates();
  }
  return updates;
}

// A CHER learner trained a little on the point task, saved without its replay.
std::string TrainedPointCheckpoint(std::vector<std::vector<float>>* worker_params) {
  LearnerCore source(testing::SmallConfig(Algo::kCher),
                     TaskFromSpec(PointTask().spec(), Algo::kCher));
  EXPECT_GT(Feed(&source, testing::PointChunks(6, 50, 0, 1, true, 3)), 100);
  *worker_params = AllParams(source.worker());
  std::ostringstream out;
  source.Save(out, /*with_replay=*/false);
  return out.str();
}

TEST(TransferTest, TheFrozenWorkerStaysBitIdenticalWhileTheManagerTrains) {
  std::vector<std::vector<float>> source_worker;
  const std::string checkpoint = TrainedPointCheckpoint(&source_worker);
  RlConfig config = testing::SmallConfig(Algo::kHrl);
  config.seed = 77;  // a different initialisation from the source's
  LearnerCore dut(config, TaskFromSpec(PointTask().spec(), Algo::kHrl));
  EXPECT_NE(AllParams(dut.worker()), source_worker);
  std::istringstream in(checkpoint);
  dut.LoadTransferWorker(in);
  EXPECT_TRUE(dut.worker_frozen());
  EXPECT_EQ(AllParams(dut.worker()), source_worker);
  const std::vector<std::vector<float>> manager_before = AllParams(*dut.manager());
  EXPECT_GT(Feed(&dut, testing::PointChunks(8, 50, 0, 1, true, 8)), 299);
  EXPECT_GT(dut.metrics().updates_manager, 29);
  EXPECT_EQ(AllParams(dut.worker()), source_worker);  // bit for bit, targets included
  const std::vector<std::vector<float>> manager_after = AllParams(*dut.manager());
  for (size_t n = 0; n < manager_after.size(); ++n) {
    EXPECT_NE(manager_after[n], manager_before[n]) << "manager network " << n << " did not train";
  }
  // a resumed transfer run (its own checkpoint, no transfer path) keeps the worker frozen
  std::ostringstream saved;
  dut.Save(saved);
  LearnerCore resumed(config, TaskFromSpec(PointTask().spec(), Algo::kHrl));
  std::istringstream saved_in(saved.str());
  resumed.Load(saved_in);
  EXPECT_TRUE(resumed.worker_frozen());
  EXPECT_GT(Feed(&resumed, testing::PointChunks(4, 50, 0, 2, true, 9)), 100);
  EXPECT_EQ(AllParams(resumed.worker()), source_worker);
}

TEST(TransferTest, TheConfigKeyLoadsTheWorkerFromAFile) {
  std::vector<std::vector<float>> source_worker;
  const std::string checkpoint = TrainedPointCheckpoint(&source_worker);
  const std::filesystem::path path =
      std::filesystem::path(::testing::TempDir()) / "transfer_test_worker.ckpt";
  std::ofstream(path, std::ios::binary) << checkpoint;
  RlConfig config = testing::SmallConfig(Algo::kHiro);
  config.transfer_worker = path.string();
  LearnerCore dut(config, TaskFromSpec(PointTask().spec(), Algo::kHiro));
  EXPECT_TRUE(dut.worker_frozen());
  EXPECT_EQ(AllParams(dut.worker()), source_worker);
  std::filesystem::remove(path);
  config.transfer_worker = path.string();
  EXPECT_THROW(LearnerCore(config, TaskFromSpec(PointTask().spec(), Algo::kHiro)), Error);
}

TEST(TransferTest, ACheckpointOfOtherSizesIsRejectedNamingBoth) {
  std::vector<std::vector<float>> source_worker;
  const std::string checkpoint = TrainedPointCheckpoint(&source_worker);
  TaskSpec task = TaskFromSpec(PointTask().spec(), Algo::kHrl);
  task.shape.obs_dim = 3;  // a point with a third coordinate
  LearnerCore dut(testing::SmallConfig(Algo::kHrl), task);
  const std::vector<std::vector<float>> before = AllParams(dut.worker());
  std::istringstream in(checkpoint);
  try {
    dut.LoadTransferWorker(in);
    FAIL() << "a worker of observation 2 loaded into one of observation 3";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("observation 2, goal 2"), std::string::npos) << what;
    EXPECT_NE(what.find("observation 3, goal 2"), std::string::npos) << what;
  }
  EXPECT_FALSE(dut.worker_frozen());
  EXPECT_EQ(AllParams(dut.worker()), before);
}

TEST(TransferTest, AnAntGatherWorkerLoadsIntoAntMaze) {
  const auto gather = envs::MakeEnvironment("ant-gather");
  const auto maze = envs::MakeEnvironment("ant-maze");
  const TaskSpec from = TaskFromSpec(gather->spec(), Algo::kHrl);
  const TaskSpec to = TaskFromSpec(maze->spec(), Algo::kCher);
  ASSERT_EQ(from.shape.obs_dim, 30);
  ASSERT_EQ(from.shape.goal_dim, 15);
  ASSERT_NE(from.shape.context_dim, to.shape.context_dim);  // only the manager's inputs differ
  RlConfig config = testing::SmallConfig(Algo::kHrl);
  LearnerCore source(config, from);
  std::ostringstream out;
  source.Save(out, /*with_replay=*/false);
  config.algo = Algo::kCher;
  config.seed = 12;
  LearnerCore dut(config, to);
  std::istringstream in(out.str());
  dut.LoadTransferWorker(in);
  EXPECT_TRUE(dut.worker_frozen());
  EXPECT_EQ(AllParams(dut.worker()), AllParams(source.worker()));
  EXPECT_NE(Params(dut.manager()->actor()).size(), Params(source.manager()->actor()).size());
}

}  // namespace
}  // namespace cher::rl
