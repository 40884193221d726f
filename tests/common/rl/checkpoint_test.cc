// Tests LearnerCore::Save/Load (common/rl/learner_core.cc): a restored learner fed the same chunks
// ends bit-identical to an uninterrupted one; and one whose products are split across threads
// (cher::nn::SetThreads) ends bit-identical to one thread's.
#include <sstream>

#include <gtest/gtest.h>

#include "common/nn/threads.h"
#include "common/rl/learner_core.h"
#include "common/util/check.h"
#include "support/point_task.h"
#include "tests/common/rl/test_chunks.h"

namespace cher::rl {
using support::PointTask;
namespace {

std::vector<nn::Vector> AllParams(LearnerCore& core) {
  std::vector<nn::Vector> out;
  for (Td3* level : {&core.worker(), core.manager()}) {
    if (!level) continue;
    for (nn::Mlp* net :
         {&level->actor(), &level->critic1(), &level->critic2(), &level->actor_target(),
          &level->critic1_target(), &level->critic2_target()}) {
      out.push_back(net->params());
    }
  }
  return out;
}

void Feed(LearnerCore& core, const std::vector<TransitionChunk>& chunks, size_t from, size_t to) {
  for (size_t i = from; i < to; ++i) {
    core.Ingest(chunks[i]);
    core.RunDueUpdates();
  }
}

TEST(CheckpointTest, RestoredLearnerContinuesBitIdentically) {
  for (const Algo algo : {Algo::kTd3, Algo::kCher}) {
    RlConfig config = testing::SmallConfig(algo);
    config.delta = -3.0;  // dynamic λ, so its state must survive too
    config.lambda_start_updates = 2;
    PointTask env;
    const TaskSpec task = TaskFromSpec(env.spec(), algo);
    // chunks of 15 steps leave periods open across the checkpoint
    const auto chunks = testing::PointChunks(40, 15, 0, 7, algo != Algo::kTd3, 21);

    LearnerCore uninterrupted(config, task);
    Feed(uninterrupted, chunks, 0, chunks.size());

    LearnerCore first(config, task);
    Feed(first, chunks, 0, 23);
    std::stringstream checkpoint;
    first.Save(checkpoint);
    LearnerCore restored(config, task);
    restored.Load(checkpoint);
    Feed(restored, chunks, 23, chunks.size());

    EXPECT_GT(uninterrupted.metrics().updates_worker, 400);
    EXPECT_EQ(restored.metrics().updates_worker, uninterrupted.metrics().updates_worker);
    EXPECT_EQ(restored.metrics().updates_manager, uninterrupted.metrics().updates_manager);
    EXPECT_EQ(restored.lambda(), uninterrupted.lambda());
    EXPECT_TRUE(AllParams(restored) == AllParams(uninterrupted)) << AlgoName(algo);
    EXPECT_EQ(restored.replay().size_transitions(), uninterrupted.replay().size_transitions());
  }
}

TEST(CheckpointTest, WithoutReplayTheBufferStartsEmpty) {
  RlConfig config = testing::SmallConfig(Algo::kHrl);
  PointTask env;
  const TaskSpec task = TaskFromSpec(env.spec(), config.algo);
  LearnerCore first(config, task);
  Feed(first, testing::PointChunks(10, 15, 0, 7, true, 22), 0, 10);
  std::stringstream checkpoint;
  first.Save(checkpoint, /*with_replay=*/false);
  LearnerCore restored(config, task);
  restored.Load(checkpoint);
  EXPECT_EQ(restored.replay().size_transitions(), 0);
  EXPECT_EQ(restored.worker().actor().params(), first.worker().actor().params());
}

TEST(CheckpointTest, RejectsAnotherAlgorithmOrTask) {
  PointTask env;
  LearnerCore td3(testing::SmallConfig(Algo::kTd3), TaskFromSpec(env.spec(), Algo::kTd3));
  std::stringstream checkpoint;
  td3.Save(checkpoint);
  LearnerCore cher(testing::SmallConfig(Algo::kCher), TaskFromSpec(env.spec(), Algo::kCher));
  EXPECT_THROW(cher.Load(checkpoint), Error);
  std::stringstream truncated(checkpoint.str().substr(0, 100));
  LearnerCore other(testing::SmallConfig(Algo::kTd3), TaskFromSpec(env.spec(), Algo::kTd3));
  EXPECT_THROW(other.Load(truncated), Error);
}

TEST(ThreadsTest, AnUpdateSequenceIsBitIdenticalAtOneTwoAndThreeThreads) {
  // the paper's widths and batch, so that every large product is split; dynamic λ, so the CHER
  // gradient and λ's own step run too
  RlConfig config = testing::SmallConfig(Algo::kCher);
  config.worker.hidden = config.manager.hidden = {256, 256};
  config.batch_size = 128;
  config.learning_starts = 200;
  config.delta = -3.0;
  config.lambda_start_updates = 2;
  PointTask env;
  const TaskSpec task = TaskFromSpec(env.spec(), Algo::kCher);
  const auto chunks = testing::PointChunks(20, 15, 0, 7, true, 22);
  std::vector<std::vector<nn::Vector>> params;
  std::vector<double> lambdas;
  for (const int threads : {1, 2, 3}) {
    nn::SetThreads(threads);
    LearnerCore core(config, task);
    Feed(core, chunks, 0, chunks.size());
    EXPECT_GT(core.metrics().updates_manager, 5);
    params.push_back(AllParams(core));
    lambdas.push_back(core.lambda());
  }
  nn::SetThreads(1);
  EXPECT_TRUE(params[1] == params[0]) << "2 threads";
  EXPECT_TRUE(params[2] == params[0]) << "3 threads";
  EXPECT_EQ(lambdas[1], lambdas[0]);
  EXPECT_EQ(lambdas[2], lambdas[0]);
}

}  // namespace
}  // namespace cher::rl
