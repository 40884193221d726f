// Tests learner/checkpointing.cc: a learner's checkpoint written and read back without a
// process, a damaged one refused for the one before it, and none at all.
#include "learner/checkpointing.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "common/rl/params_hash.h"
#include "support/point_task.h"
#include "tests/common/rl/test_chunks.h"
#include "tests/common/util/temp_dir.h"

namespace cher::learner {
namespace {

namespace fs = std::filesystem;

class CheckpointingTest : public ::testing::Test {
 protected:
  Checkpointing Make() {
    return Checkpointing(dir_.string(), 1000, /*with_replay=*/true,
                         [this](const std::string& line) { log_ += line + "\n"; });
  }
  // a CHER core on the point task fed `chunks` chunks of 50 steps, and its recorder
  void Feed(rl::LearnerCore& core, Recorder& recorder, int chunks, uint64_t seed) const {
    for (const auto& chunk : rl::testing::PointChunks(chunks, 50, 0, 1, true, seed)) {
      core.Ingest(chunk);
      recorder.TrackEpisodes(chunk, core.metrics().steps);
      core.RunDueUpdates();
    }
  }

  const envs::EnvSpec task_ = support::PointTask().spec();
  const rl::RlConfig config_ = rl::testing::SmallConfig(rl::Algo::kCher);
  testing::TempDir temp_;
  const fs::path& dir_ = temp_.path();
  std::string log_;
};

TEST_F(CheckpointingTest, ACheckpointRestoresTheCoreTheRecorderAndTheNextCheckpointsStep) {
  rl::LearnerCore core(config_, rl::TaskFromSpec(task_, rl::Algo::kCher));
  Recorder recorder(dir_.string(), task_, 1);
  Feed(core, recorder, 24, 3);  // 1 200 steps: 24 episodes of the point task's 50
  Checkpointing dut = Make();
  ASSERT_TRUE(dut.DueAt(core.metrics().steps));
  EXPECT_EQ(dut.next_at(), 2000);
  dut.Write(core, recorder);
  EXPECT_NE(log_.find("checkpoint at step 1200"), std::string::npos) << log_;

  rl::LearnerCore restored(config_, rl::TaskFromSpec(task_, rl::Algo::kCher));
  Recorder restored_recorder(dir_.string(), task_, 1);
  Checkpointing reader = Make();
  reader.Restore(&restored, &restored_recorder);
  EXPECT_EQ(rl::ToText(rl::HashParams(restored)), rl::ToText(rl::HashParams(core)));
  EXPECT_EQ(restored.metrics().steps, 1200);
  EXPECT_EQ(restored.metrics().updates_worker, core.metrics().updates_worker);
  EXPECT_EQ(restored_recorder.episodes(), 24);
  EXPECT_EQ(reader.next_at(), 2000);
}

TEST_F(CheckpointingTest, ADamagedLatestIsMovedAsideAndThePreviousOneResumes) {
  rl::LearnerCore core(config_, rl::TaskFromSpec(task_, rl::Algo::kCher));
  Recorder recorder(dir_.string(), task_, 1);
  Checkpointing dut = Make();
  Feed(core, recorder, 20, 4);
  dut.Write(core, recorder);  // step 1000: previous, once the next is written
  Feed(core, recorder, 20, 5);
  dut.Write(core, recorder);  // step 2000: latest
  const std::string latest = (dir_ / "checkpoints" / "latest.ckpt").string();
  {
    std::fstream file(latest, std::ios::in | std::ios::out | std::ios::binary);
    file.seekp(static_cast<std::streamoff>(fs::file_size(latest) / 2));
    file.put('\x5a');  // one byte of bit rot in the middle
  }
  rl::LearnerCore restored(config_, rl::TaskFromSpec(task_, rl::Algo::kCher));
  Recorder restored_recorder(dir_.string(), task_, 1);
  log_.clear();
  Make().Restore(&restored, &restored_recorder);
  EXPECT_EQ(restored.metrics().steps, 1000);
  EXPECT_NE(log_.find("checkpoint refused"), std::string::npos) << log_;
  EXPECT_NE(log_.find("resuming from the previous checkpoint"), std::string::npos) << log_;
  EXPECT_TRUE(fs::exists(latest + ".damaged"));
  EXPECT_FALSE(fs::exists(latest));
}

TEST_F(CheckpointingTest, ResumingWithoutACheckpointSaysNoneWasWritten) {
  rl::LearnerCore core(config_, rl::TaskFromSpec(task_, rl::Algo::kCher));
  Recorder recorder(dir_.string(), task_, 1);
  try {
    Make().Restore(&core, &recorder);
    FAIL() << "restored from nothing";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no usable checkpoint"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("none written"), std::string::npos) << e.what();
  }
}

TEST_F(CheckpointingTest, ACheckpointIsDueOnceEachEveryStepsHowFarTheStepsJumped) {
  Checkpointing dut = Make();
  EXPECT_FALSE(dut.DueAt(999));
  EXPECT_TRUE(dut.DueAt(1000));
  EXPECT_FALSE(dut.DueAt(1999));
  EXPECT_TRUE(dut.DueAt(3500));  // two were skipped by a big chunk: one checkpoint, not three
  EXPECT_EQ(dut.next_at(), 4000);
}

}  // namespace
}  // namespace cher::learner
