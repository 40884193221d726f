// Tests common/config/learner_memory.cc: the estimate against what a LearnerCore allocates, and
// the refusal of a learner the machine cannot hold.
#include "common/config/learner_memory.h"

#include <malloc.h>

#include <string>

#include <gtest/gtest.h>

#include "common/config/toml_text.h"
#include "common/rl/learner_core.h"
#include "common/util/check.h"

namespace cher::config {
namespace {

// [task] of ant-maze as its environment resolves it (a run's config.toml); visual-ant-maze has the
// same sizes and a 32 × 32 frame the manager sees instead of the ant's x, y.
const char* const kAntMazeTask = R"(
[task]
name = "ant-maze"
obs_dim = 30
context_dim = 2
action_low = [-30.0, -30.0, -30.0, -30.0, -30.0, -30.0, -30.0, -30.0]
action_high = [30.0, 30.0, 30.0, 30.0, 30.0, 30.0, 30.0, 30.0]
goal_indices = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14]
goal_low = [-10.0, -10.0, -0.5, -1.0, -1.0, -1.0, -1.0, -0.5, -0.3, -0.5, -0.3, -0.5, -0.3, -0.5, -0.3]
goal_high = [10.0, 10.0, 0.5, 1.0, 1.0, 1.0, 1.0, 0.5, 0.3, 0.5, 0.3, 0.5, 0.3, 0.5, 0.3]
horizon = 500
reward_scale = 0.1
default_lambda = 0.005
info_names = ["success", "distance"]
)";
const char* const kVisualFrame =
    "image_height = 32\nimage_width = 32\nmanager_hidden_obs = [0, 1]\n";

// The shipped config of `name` with the ant's [task] (and `extra` over the shipped [algo]).
RunConfig Shipped(const std::string& name, const std::string& extra = "", bool visual = false) {
  const std::string shipped = ReadTextFile(CHER_SOURCE_DIR "/configs/" + name + ".toml", "config");
  std::string task = kAntMazeTask;
  if (visual) task += kVisualFrame;
  return ParseRunConfig(shipped + extra + task, name);
}

constexpr double kMiB = 1 << 20;

int64_t HeapInUse() {
  const struct mallinfo2 info = mallinfo2();
  return static_cast<int64_t>(info.uordblks + info.hblkhd);
}

// What a LearnerCore of `config` allocates, through two chunks and one update of every kind.
double CoreBytes(const RunConfig& config) {
  const int64_t before = HeapInUse();
  rl::LearnerCore core(config.algo, TaskOf(config));
  for (int seq = 0; seq < 2; ++seq) {
    TransitionChunk chunk = ChunkHeaderOf(config);
    chunk.actor_incarnation = 1;
    chunk.seq = seq;
    chunk.image_bytes = config.task.image_bytes();
    chunk.Resize(50, 0);
    for (int t = 0; t < 50; ++t) chunk.period_start[t] = t % config.algo.meta_period == 0;
    EXPECT_EQ(core.Ingest(chunk), rl::IngestStatus::kAccepted);
  }
  core.UpdateOnce();
  core.UpdateOnce();
  return static_cast<double>(HeapInUse() - before);
}

// Every update of the hierarchy on each UpdateOnce.
const char* const kEveryUpdate =
    "[algo]\nworker_actor_every = 1\nmanager_critic_every = 1\nmanager_actor_every = 1\n";

TEST(LearnerMemoryTest, TheDefaultAntMazeLearnerIsAsLargeAsACampaignLearner) {
  const LearnerMemory dut = EstimateLearnerMemory(Shipped("ant-maze-cher"));
  // campaign row 7's two ant-four-rooms learners (ant-maze's sizes, the shipped settings) peaked
  // at 429 MiB resident (VmHWM), through a resume and their checkpoints
  const double measured = 429 * kMiB;
  EXPECT_GT(dut.total(), measured / 2);
  EXPECT_LT(dut.total(), measured * 2);
  EXPECT_LT(dut.total(), 1024 * kMiB);  // under 1 GiB, as designed
  EXPECT_EQ(dut.dominant_key(), "algo.buffer_transitions");
  // 200 000 steps of 89 floats and 3 flags, 20 000 period lengths
  EXPECT_DOUBLE_EQ(dut.replay, 200000 * (89 * 4 + 3) + 20000 * 4);
}

TEST(LearnerMemoryTest, ReplayNetworksAndBatchesAreWhatTheCoreAllocates) {
  struct Case {
    const char* what;
    RunConfig config;
  };
  const Case cases[] = {
      {"the default ant-maze (its replay)", Shipped("ant-maze-cher", kEveryUpdate)},
      {"a batch of 2048 (its columns)",
       Shipped("ant-maze-hiro", std::string(kEveryUpdate) +
                                    "batch_size = 2048\nbuffer_transitions = 1000\n"
                                    "[algo.worker]\nhidden = [64, 64]\n"
                                    "[algo.manager]\nhidden = [64, 64]\n")},
      {"visual-ant-maze (frames, encoders)",
       Shipped("visual-ant-maze-cher",
               std::string(kEveryUpdate) + "batch_size = 32\nbuffer_transitions = 20000\n", true)},
  };
  for (const Case& c : cases) {
    const LearnerMemory estimate = EstimateLearnerMemory(c.config);
    const double held = estimate.replay + estimate.networks + estimate.batches;
    const double allocated = CoreBytes(c.config);
    EXPECT_GT(held, allocated / 1.3) << c.what << ": estimated " << held / kMiB
                                     << " MiB, allocated " << allocated / kMiB << " MiB";
    EXPECT_LT(held, allocated * 1.3) << c.what << ": estimated " << held / kMiB
                                     << " MiB, allocated " << allocated / kMiB << " MiB";
  }
}

// The error CheckLearnerMemory gives `config` under `limit_bytes` ("" when it passes).
std::string Refusal(const RunConfig& config, int64_t limit_bytes) {
  try {
    CheckLearnerMemory(config, limit_bytes, "my.toml");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(LearnerMemoryTest, ALearnerLargerThanTheMachineIsRefusedNamingTheKeyThatWeighsMost) {
  const int64_t machine = int64_t{24} << 30;  // this project's machine: 24 GiB
  EXPECT_EQ(Refusal(Shipped("ant-maze-cher"), machine), "");
  EXPECT_EQ(Refusal(Shipped("visual-ant-maze-cher", "", true), machine), "");
  // 3·10⁸ transitions ran the machine into the OOM killer, restarted into the same wall
  const std::string buffer =
      Refusal(Shipped("ant-maze-cher", "[algo]\nbuffer_transitions = 300000000\n"), machine);
  for (const char* part : {"my.toml", "'algo.buffer_transitions' = 300000000",
                           "more than the 24.0 GiB", "GiB of memory"}) {
    EXPECT_NE(buffer.find(part), std::string::npos) << buffer;
  }
  const std::string batch =
      Refusal(Shipped("ant-maze-cher", "[algo]\nbatch_size = 500000\n"), machine);
  EXPECT_NE(batch.find("'algo.batch_size' = 500000"), std::string::npos) << batch;
  const std::string wide = Refusal(
      Shipped("ant-maze-cher", "[algo.manager]\nhidden = [4096, 4096, 4096, 4096]\n"), 1 << 30);
  EXPECT_NE(wide.find("'algo.manager.hidden' = [4096, 4096, 4096, 4096]"), std::string::npos)
      << wide;
  // without the replay in its checkpoints, a learner holds less
  const RunConfig kept = Shipped("ant-maze-cher");
  const RunConfig light = Shipped("ant-maze-cher", "[learner]\ncheckpoint_replay = false\n");
  EXPECT_LT(EstimateLearnerMemory(light).total(), EstimateLearnerMemory(kept).total() / 2);
}

TEST(LearnerMemoryTest, TheMachineHasMemory) {
  const int64_t bytes = MachineMemoryBytes();
  EXPECT_GT(bytes, int64_t{256} << 20);
  EXPECT_LT(bytes, int64_t{1} << 50);
}

}  // namespace
}  // namespace cher::config
