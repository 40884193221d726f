// Tests learner/checkpointing.cc: a learner's checkpoint written and read back without a
// process, a damaged one refused for the one before it, and none at all.
#include "learner/checkpointing.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "common/rl/checkpoint_file.h"
#include "common/rl/params_hash.h"
#include "common/util/binary_io.h"
#include "support/point_task.h"
#include "tests/common/rl/test_chunks.h"
#include "tests/common/util/temp_dir.h"

namespace cher::learner {
namespace {

namespace fs = std::filesystem;

class CheckpointingTest : public ::testing::Test {
 protected:
  Checkpointing Make(const std::string& run_id = "point-cher-s0-aaaaaa", int64_t hash = 42) {
    return Checkpointing(dir_.string(), 1000, /*with_replay=*/true, {run_id, hash, 0},
                         [this](const std::string& line) { log_ += line + "\n"; });
  }
  static EvalSchedule Schedule() { return EvalSchedule(rl::EvalGrid{500, 3000}); }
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
  EvalSchedule schedule = Schedule();
  dut.Write(core, recorder, schedule);
  EXPECT_NE(log_.find("checkpoint at step 1200"), std::string::npos) << log_;

  rl::LearnerCore restored(config_, rl::TaskFromSpec(task_, rl::Algo::kCher));
  Recorder restored_recorder(dir_.string(), task_, 1);
  Checkpointing reader = Make();
  EvalSchedule restored_schedule = Schedule();
  reader.Restore(&restored, &restored_recorder, &restored_schedule);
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
  const EvalSchedule schedule = Schedule();
  Feed(core, recorder, 20, 4);
  dut.Write(core, recorder, schedule);  // step 1000: previous, once the next is written
  Feed(core, recorder, 20, 5);
  dut.Write(core, recorder, schedule);  // step 2000: latest
  const std::string latest = (dir_ / "checkpoints" / "latest.ckpt").string();
  {
    std::fstream file(latest, std::ios::in | std::ios::out | std::ios::binary);
    file.seekp(static_cast<std::streamoff>(fs::file_size(latest) / 2));
    file.put('\x5a');  // one byte of bit rot in the middle
  }
  rl::LearnerCore restored(config_, rl::TaskFromSpec(task_, rl::Algo::kCher));
  Recorder restored_recorder(dir_.string(), task_, 1);
  log_.clear();
  EvalSchedule restored_schedule = Schedule();
  Make().Restore(&restored, &restored_recorder, &restored_schedule);
  EXPECT_EQ(restored.metrics().steps, 1000);
  EXPECT_NE(log_.find("checkpoint refused"), std::string::npos) << log_;
  EXPECT_NE(log_.find("resuming from the previous checkpoint"), std::string::npos) << log_;
  EXPECT_TRUE(fs::exists(latest + ".damaged"));
  EXPECT_FALSE(fs::exists(latest));
}

TEST_F(CheckpointingTest, ResumingWithoutACheckpointSaysNoneWasWritten) {
  rl::LearnerCore core(config_, rl::TaskFromSpec(task_, rl::Algo::kCher));
  Recorder recorder(dir_.string(), task_, 1);
  EvalSchedule schedule = Schedule();
  try {
    Make().Restore(&core, &recorder, &schedule);
    FAIL() << "restored from nothing";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no usable checkpoint"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("none written"), std::string::npos) << e.what();
  }
}

TEST_F(CheckpointingTest, TheEvaluationsOwedTravelInTheCheckpoint) {
  rl::LearnerCore core(config_, rl::TaskFromSpec(task_, rl::Algo::kCher));
  Recorder recorder(dir_.string(), task_, 1);
  Feed(core, recorder, 24, 3);
  // the run passed steps 500 and 1000; 500 was evaluated, 1000 is owed
  EvalSchedule schedule = Schedule();
  for (int64_t version : {3, 5}) {
    WeightsVersion weights = core.PolicyWeights();
    weights.version = version;
    weights.net_params[0][0] = static_cast<float>(version);
    schedule.Take(weights);
  }
  schedule.Recorded(500);
  Make().Write(core, recorder, schedule);

  rl::LearnerCore restored(config_, rl::TaskFromSpec(task_, rl::Algo::kCher));
  Recorder restored_recorder(dir_.string(), task_, 1);
  EvalSchedule dut = Schedule();
  Make().Restore(&restored, &restored_recorder, &dut);
  EXPECT_EQ(dut.next_step(), 1500);
  ASSERT_EQ(dut.pending(), 1u);
  ASSERT_NE(dut.Oldest(), nullptr);
  EXPECT_EQ(dut.Oldest()->learner_steps, 1000);
  EXPECT_EQ(dut.Oldest()->version, 5);
  EXPECT_EQ(dut.Oldest()->net_params, schedule.Oldest()->net_params);
  // a schedule of another grid is not this run's
  EvalSchedule other(rl::EvalGrid{1000, 3000});
  EXPECT_THROW(Make().Restore(&restored, &restored_recorder, &other), Error);
}

TEST_F(CheckpointingTest, ACheckpointOfAnotherRunOrOfOtherSettingsIsRefusedAndLeftInPlace) {
  rl::LearnerCore core(config_, rl::TaskFromSpec(task_, rl::Algo::kCher));
  Recorder recorder(dir_.string(), task_, 1);
  Feed(core, recorder, 20, 4);
  // another run's latest.ckpt copied into this run directory
  Make("point-cher-s1-bbbbbb", 42).Write(core, recorder, Schedule());
  const std::string latest = (dir_ / "checkpoints" / "latest.ckpt").string();
  rl::LearnerCore restored(config_, rl::TaskFromSpec(task_, rl::Algo::kCher));
  EvalSchedule schedule = Schedule();
  try {
    Make().Restore(&restored, &recorder, &schedule);
    FAIL() << "another run's checkpoint was taken up";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("point-cher-s1-bbbbbb (step 1000)"), std::string::npos) << what;
    EXPECT_NE(what.find("not of this run, point-cher-s0-aaaaaa"), std::string::npos) << what;
  }
  EXPECT_TRUE(fs::exists(latest));  // not damaged: nothing is moved aside
  EXPECT_EQ(restored.metrics().steps, 0);
  // this run's checkpoint, but its config since changed a setting that decides results
  Make("point-cher-s0-aaaaaa", 42).Write(core, recorder, Schedule());
  try {
    Make("point-cher-s0-aaaaaa", 43).Restore(&restored, &recorder, &schedule);
    FAIL() << "a checkpoint of other settings was taken up";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("identity hash 42, this config's 43"), std::string::npos)
        << e.what();
  }
}

TEST_F(CheckpointingTest, ACheckpointWithoutSectionsOfItsOwnResumesOwingNoEvaluation) {
  rl::LearnerCore core(config_, rl::TaskFromSpec(task_, rl::Algo::kCher));
  Recorder recorder(dir_.string(), task_, 1);
  Feed(core, recorder, 24, 3);
  // what a learner before run identities and schedules wrote: the core and process parts alone
  std::ostringstream core_part;
  core.Save(core_part, true);
  std::ostringstream process;
  BinaryWriter writer(&process);
  writer.WriteTag("learner-process");
  recorder.SaveTotals(writer);
  writer.Write<int64_t>(2000);
  recorder.SaveOpenEpisodes(writer);
  writer.WriteTag("end");
  fs::create_directories(dir_ / "checkpoints");
  std::ofstream((dir_ / "checkpoints" / "latest.ckpt").string(), std::ios::binary)
      << rl::EncodeCheckpoint(core_part.str(), process.str());
  rl::LearnerCore restored(config_, rl::TaskFromSpec(task_, rl::Algo::kCher));
  Recorder restored_recorder(dir_.string(), task_, 1);
  EvalSchedule dut = Schedule();
  Make().Restore(&restored, &restored_recorder, &dut);
  EXPECT_EQ(restored.metrics().steps, 1200);
  EXPECT_EQ(dut.next_step(), 1500);
  EXPECT_EQ(dut.pending(), 0u);
  EXPECT_NE(log_.find("predates run identities"), std::string::npos) << log_;
  EXPECT_NE(log_.find("predates evaluation schedules"), std::string::npos) << log_;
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
