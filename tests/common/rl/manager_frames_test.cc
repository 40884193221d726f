// Tests the learning core on a task whose manager sees a frame (visual-ant-maze's shape, on
// PointTask's steps with synthetic frames): the replay keeps each period's two frames, the
// manager networks read them through their encoder with the hidden observation zeroed, and the
// learner trains, publishes and checkpoints with them.
#include <map>
#include <sstream>
#include <vector>

#include <gtest/gtest.h>

#include "common/rl/learner_core.h"
#include "common/rl/manager_input.h"
#include "common/rl/policy.h"
#include "support/point_task.h"
#include "tests/common/rl/test_chunks.h"

namespace cher::rl {
using support::PointTask;
namespace {

constexpr nn::ImageShape kFrame{16, 16, 3};

TaskSpec FrameTask(Algo algo) {
  PointTask env;
  TaskSpec task = TaskFromSpec(env.spec(), algo);
  task.image = kFrame;
  task.manager_hidden_obs = {0, 1};
  return task;
}

// PointTask chunks with frames: every byte of step t's frame is t mod 251, of its next frame
// (t + 1) mod 251, t counted over the whole stream
std::vector<TransitionChunk> FrameChunks(int count, int steps, uint64_t seed) {
  std::vector<TransitionChunk> chunks = testing::PointChunks(count, steps, 0, 1, true, seed);
  int64_t t = 0;
  for (TransitionChunk& c : chunks) {
    c.image_bytes = static_cast<int32_t>(kFrame.size());
    c.image.resize(static_cast<size_t>(c.num_steps) * c.image_bytes);
    c.next_image.resize(c.image.size());
    for (int i = 0; i < c.num_steps; ++i, ++t) {
      std::fill_n(c.image.begin() + int64_t{i} * c.image_bytes, c.image_bytes,
                  static_cast<uint8_t>(t % 251));
      std::fill_n(c.next_image.begin() + int64_t{i} * c.image_bytes, c.image_bytes,
                  static_cast<uint8_t>((t + 1) % 251));
    }
  }
  return chunks;
}

TEST(ManagerFramesTest, TheReplayKeepsThePeriodsFirstFrameAndTheFrameAfterItsEnd) {
  const TaskSpec task = FrameTask(Algo::kCher);
  HierarchicalReplay dut(task.shape, task.goals, 10, 10000, 0.5, {},
                         static_cast<int>(kFrame.size()));
  const std::vector<TransitionChunk> chunks = FrameChunks(4, 25, 3);
  // where each step starts, by its first observation value (distinct in a random walk)
  std::map<std::pair<float, float>, int64_t> step_of;
  int64_t t = 0;
  for (const TransitionChunk& c : chunks) {
    ASSERT_EQ(dut.Ingest(c), IngestStatus::kAccepted);
    for (int i = 0; i < c.num_steps; ++i, ++t) {
      step_of[{c.obs[int64_t{i} * c.obs_dim], c.obs[int64_t{i} * c.obs_dim + 1]}] = t;
    }
  }
  ASSERT_EQ(dut.size_periods(), 10);
  Rng rng(4);
  ManagerBatch b;
  dut.SampleManager(64, rng, &b);
  ASSERT_EQ(b.image.rows(), kFrame.size());
  for (int j = 0; j < 64; ++j) {
    const auto found = step_of.find({b.state(0, j), b.state(1, j)});
    ASSERT_NE(found, step_of.end());
    const int64_t start = found->second;
    // PointTask's periods here are whole: 10 steps, so the end frame is that of step start + 10
    EXPECT_FLOAT_EQ(b.image(0, j), static_cast<float>(start % 251) / 255.f);
    EXPECT_FLOAT_EQ(b.image(kFrame.size() - 1, j), static_cast<float>(start % 251) / 255.f);
    EXPECT_FLOAT_EQ(b.next_image(5, j), static_cast<float>((start + 10) % 251) / 255.f);
  }
}

TEST(ManagerFramesTest, AChunkWithoutFramesOrOfAnotherSizeIsRejected) {
  const TaskSpec task = FrameTask(Algo::kCher);
  HierarchicalReplay dut(task.shape, task.goals, 10, 10000, 0.5, {},
                         static_cast<int>(kFrame.size()));
  EXPECT_EQ(dut.Ingest(testing::PointChunks(1, 25, 0, 1, true, 5)[0]),
            IngestStatus::kRejectedDimensions);
  TransitionChunk short_frames = FrameChunks(1, 25, 6)[0];
  short_frames.next_image.pop_back();
  EXPECT_EQ(dut.Ingest(short_frames), IngestStatus::kRejectedDimensions);
  EXPECT_EQ(dut.counters().rejected_dimensions, 2);
}

TEST(ManagerFramesTest, TheManagerInputIsTheFrameThenTheStateWithTheHiddenValuesZeroed) {
  const TaskSpec task = FrameTask(Algo::kCher);
  const int state_rows = task.shape.obs_dim + task.shape.context_dim;
  nn::Matrix state = nn::Matrix::Random(state_rows, 3);
  nn::Matrix image = nn::Matrix::Random(kFrame.size(), 3);
  nn::Matrix workspace;
  const nn::Matrix& in = ManagerInput(task, state, image, &workspace);
  ASSERT_EQ(in.rows(), ManagerStateDim(task));
  EXPECT_EQ(in.topRows(kFrame.size()), image);
  EXPECT_TRUE(in.row(kFrame.size()).isZero());
  EXPECT_TRUE(in.row(kFrame.size() + 1).isZero());
  EXPECT_EQ(in.bottomRows(state_rows - 2), state.bottomRows(state_rows - 2));
  // one acting step reads the same from bytes
  std::vector<uint8_t> bytes(kFrame.size(), 51);
  std::vector<float> obs(state.col(1).data(), state.col(1).data() + task.shape.obs_dim);
  std::vector<float> context(state.col(1).data() + task.shape.obs_dim,
                             state.col(1).data() + state_rows);
  std::vector<float> one(ManagerStateDim(task));
  ManagerInput(task, bytes.data(), obs.data(), context.data(), one.data());
  EXPECT_FLOAT_EQ(one[0], 0.2f);
  EXPECT_EQ(one[kFrame.size()], 0.f);
  EXPECT_EQ(one[kFrame.size() + 1], 0.f);
  EXPECT_FLOAT_EQ(one[kFrame.size() + 2], state(2, 1));
  // a task without a frame or hidden values reads its state as it is, without a copy
  PointTask env;
  const TaskSpec plain = TaskFromSpec(env.spec(), Algo::kCher);
  EXPECT_EQ(&ManagerInput(plain, state, image, &workspace), &state);
}

TEST(ManagerFramesTest, CherAndHiroTrainPublishAndCheckpointWithFrames) {
  for (const Algo algo : {Algo::kCher, Algo::kHiro}) {
    RlConfig config = testing::SmallConfig(algo);
    const TaskSpec task = FrameTask(algo);
    LearnerCore core(config, task);
    ASSERT_NE(core.manager(), nullptr);
    EXPECT_TRUE(core.manager()->actor().shape().conv.has_value());
    EXPECT_TRUE(core.manager()->critic1().shape().conv.has_value());
    EXPECT_FALSE(core.worker().actor().shape().conv.has_value());
    int64_t updates = 0;
    for (const auto& chunk : FrameChunks(8, 25, 7)) {
      ASSERT_EQ(core.Ingest(chunk), IngestStatus::kAccepted);
      updates += core.RunDueUpdates();
    }
    ASSERT_GT(updates, 0);
    EXPECT_GT(core.metrics().updates_manager, 0);
    EXPECT_TRUE(std::isfinite(core.metrics().critic_loss_manager));
    EXPECT_TRUE(std::isfinite(core.metrics().actor_loss_manager));

    // the actors' manager fits the published weights and acts on the frame
    ActingPolicy policy(config, task, {});
    policy.SetWeights(core.PolicyWeights());
    std::vector<float> obs(task.shape.obs_dim, 0.5f), context(task.shape.context_dim, 0.f);
    std::vector<float> action(task.shape.action_dim);
    std::vector<uint8_t> dark(kFrame.size(), 0), bright(kFrame.size(), 255);
    Rng rng(1);
    policy.BeginEpisode();
    policy.Act(obs.data(), context.data(), ActMode::kDeterministic, rng, action.data(),
               dark.data());
    const std::vector<float> goal_dark = policy.goal();
    policy.BeginEpisode();
    policy.Act(obs.data(), context.data(), ActMode::kDeterministic, rng, action.data(),
               bright.data());
    EXPECT_NE(policy.goal(), goal_dark) << "the manager's goal does not depend on the frame";

    // a checkpoint with the frames in its replay restores to the same learner
    std::stringstream first;
    core.Save(first);
    LearnerCore restored(config, task);
    restored.Load(first);
    std::stringstream second;
    restored.Save(second);
    EXPECT_EQ(first.str(), second.str()) << AlgoName(algo);
  }
}

TEST(ManagerFramesTest, AlgorithmsWithoutFramesRefuseSuchATask) {
  EXPECT_THROW(LearnerCore(testing::SmallConfig(Algo::kHac), FrameTask(Algo::kHac)), Error);
  EXPECT_THROW(LearnerCore(testing::SmallConfig(Algo::kTd3), FrameTask(Algo::kTd3)), Error);
}

}  // namespace
}  // namespace cher::rl
