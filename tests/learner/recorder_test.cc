// Tests learner/recorder.cc: the run files a learner writes, from synthetic chunks, evaluation
// episodes and counters, without a process or LCM.
#include "learner/recorder.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "common/util/csv.h"
#include "common/util/process.h"
#include "support/point_task.h"
#include "tests/common/util/temp_dir.h"

namespace cher::learner {
namespace {

namespace fs = std::filesystem;

class RecorderTest : public ::testing::Test {
 protected:
  std::string File(const char* name) const { return (temp_.path() / name).string(); }

  // the point task: success (its only info value) and three evaluation targets
  const envs::EnvSpec task_ = support::PointTask().spec();
  testing::TempDir temp_;
  const fs::path& dir_ = temp_.path();
};

// `rewards.size()` steps of one actor, the episode ending (truncated) after the steps in `ends`
TransitionChunk Chunk(int32_t actor, const std::vector<float>& rewards,
                      const std::vector<int>& ends, float success) {
  TransitionChunk chunk;
  chunk.actor_id = actor;
  chunk.actor_incarnation = 100 + actor;
  chunk.info_names = {"success"};
  chunk.Resize(static_cast<int32_t>(rewards.size()), 1);
  for (size_t t = 0; t < rewards.size(); ++t) {
    chunk.reward[t] = rewards[t];
    chunk.info[t] = success;
  }
  for (int end : ends) chunk.truncated[static_cast<size_t>(end)] = 1;
  return chunk;
}

// episode `index` of the block of the evaluation at grid step 5000, version `version`
EpisodeSummary EvalEpisode(int64_t version, int target, bool success, double ret, int64_t index,
                           int64_t step = 5000) {
  EpisodeSummary episode;
  episode.is_eval = true;
  episode.episode_index = index;
  episode.weights_version = version;
  episode.learner_steps = step;
  episode.target_index = target;
  episode.success = success;
  episode.episode_return = ret;
  return episode;
}

TEST_F(RecorderTest, AnEpisodeSpanningChunksIsOneRowWithItsWholeReturnAndLength) {
  Recorder dut(dir_.string(), task_, 2);
  // actor 0: an episode of 2 + 3 steps across two chunks, actor 1's chunk in between
  dut.TrackEpisodes(Chunk(0, {1, 2}, {}, 0), 10);
  dut.TrackEpisodes(Chunk(1, {-1, -1}, {1}, 1), 12);
  dut.TrackEpisodes(Chunk(0, {3, 4, 5}, {2}, 0), 15);
  dut.Flush();
  const CsvTable table = CsvTable::Read(File("episodes.csv"));
  ASSERT_EQ(table.rows().size(), 2u);
  EXPECT_EQ(table.rows()[0], (std::vector<std::string>{"1", "101", "12", "-2", "2", "1"}));
  EXPECT_EQ(table.rows()[1], (std::vector<std::string>{"0", "100", "15", "15", "5", "0"}));
  EXPECT_EQ(dut.episodes(), 2);
}

TEST_F(RecorderTest, AnEvaluationIsWrittenOnceEveryTargetHasItsEpisodes) {
  Recorder dut(dir_.string(), task_, 2);
  // version 7: targets 0, 1, 2 with two episodes each; success 2/2, 1/2, 0/2
  const bool successes[3][2] = {{true, true}, {true, false}, {false, false}};
  for (int target = 0; target < 3; ++target) {
    for (int e = 0; e < 2; ++e) {
      const bool last = target == 2 && e == 1;
      const std::optional<Evaluation> evaluation = dut.AddEvalEpisode(
          EvalEpisode(7, target, successes[target][e], -10.0 * (e + 1), 2 * target + e));
      ASSERT_EQ(evaluation.has_value(), last) << target << " " << e;
      if (!last) continue;
      EXPECT_EQ(evaluation->weights_version, 7);
      EXPECT_EQ(evaluation->learner_steps, 5000);
      EXPECT_EQ(evaluation->episodes, 6);
      EXPECT_DOUBLE_EQ(evaluation->success, 0.5);
      EXPECT_DOUBLE_EQ(evaluation->ret, -15.0);
    }
  }
  const CsvTable table = CsvTable::Read(File("eval.csv"));
  ASSERT_EQ(table.rows().size(), 1u);
  EXPECT_EQ(table.Last("success_rate"), 0.5);
  EXPECT_EQ(table.Last("success_t0"), 1.0);
  EXPECT_EQ(table.Last("success_t1"), 0.5);
  EXPECT_EQ(table.Last("success_t2"), 0.0);
  EXPECT_EQ(table.Last("average_return"), -15.0);
  EXPECT_DOUBLE_EQ(dut.last_eval_success(), 0.5);
}

TEST_F(RecorderTest, AnEvaluationPlayedAgainCountsEachEpisodeOnceAndIsWrittenOnce) {
  Recorder dut(dir_.string(), task_, 2);
  // a restarted eval actor plays the block of step 5000 again: episodes 0-2 twice, the second
  // time with other returns, which must not be added in
  for (int index = 0; index < 3; ++index) {
    EXPECT_FALSE(dut.AddEvalEpisode(EvalEpisode(4, index / 2, true, -1.0, index)));
  }
  for (int index = 0; index < 6; ++index) {
    const auto evaluation = dut.AddEvalEpisode(EvalEpisode(4, index / 2, index < 3, -3.0, index));
    ASSERT_EQ(evaluation.has_value(), index == 5) << index;
    if (evaluation) {
      EXPECT_EQ(evaluation->episodes, 6);
      EXPECT_DOUBLE_EQ(evaluation->ret, (3 * -1.0 + 3 * -3.0) / 6);
      EXPECT_DOUBLE_EQ(evaluation->success, 0.5);
    }
  }
  // the row is written; the step's episodes, played a third time, change nothing
  for (int index = 0; index < 6; ++index) {
    EXPECT_FALSE(dut.AddEvalEpisode(EvalEpisode(4, index / 2, false, -9.0, index)));
  }
  // an index outside the block is nobody's episode
  EXPECT_FALSE(dut.AddEvalEpisode(EvalEpisode(4, 0, true, -1.0, 6, 10000)));
  EXPECT_FALSE(dut.AddEvalEpisode(EvalEpisode(4, 0, true, -1.0, -1, 10000)));
  const CsvTable table = CsvTable::Read(File("eval.csv"));
  ASSERT_EQ(table.rows().size(), 1u);
  EXPECT_EQ(table.Last("steps"), 5000);
  EXPECT_EQ(table.Last("average_return"), -2.0);
  EXPECT_EQ(dut.recorded_eval_steps(), (std::set<int64_t>{5000}));
}

TEST_F(RecorderTest, ARecorderOpenedOnAnEvalCsvKnowsItsStepsUntilASupersedeMovesThem) {
  {
    Recorder first(dir_.string(), task_, 1);
    for (int64_t step : {5000, 10000}) {
      for (int target = 0; target < 3; ++target) {
        first.AddEvalEpisode(EvalEpisode(1, target, true, -1, target, step));
      }
    }
  }
  Recorder dut(dir_.string(), task_, 1);
  EXPECT_EQ(dut.recorded_eval_steps(), (std::set<int64_t>{5000, 10000}));
  EXPECT_FALSE(dut.AddEvalEpisode(EvalEpisode(1, 0, true, -1, 0, 10000)));
  dut.SupersedeAfter(7000);  // a resume from step 7000: the row at 10000 is moved aside
  EXPECT_EQ(dut.recorded_eval_steps(), (std::set<int64_t>{5000}));
}

TEST_F(RecorderTest, AProgressRowCarriesTheCountersTheEpisodesAndTheLastEvaluation) {
  Recorder dut(dir_.string(), task_, 1);
  dut.StartClock(0, 0);
  dut.TrackEpisodes(Chunk(0, {-4, -2}, {1}, 0), 2);
  for (int target = 0; target < 3; ++target) {
    dut.AddEvalEpisode(EvalEpisode(3, target, true, -1, target));
  }
  rl::LearnerMetrics metrics;
  metrics.steps = 2000;
  metrics.updates_worker = 1500;
  metrics.lambda = 0.25;
  const ProgressFigures figures = dut.WriteProgress(metrics, 3, 1800);
  EXPECT_DOUBLE_EQ(figures.return_mean100, -6.0);
  EXPECT_GT(figures.steps_per_s, 0.0);
  const CsvTable table = CsvTable::Read(File("progress.csv"));
  ASSERT_EQ(table.rows().size(), 1u);
  EXPECT_EQ(table.header(), ProgressColumns());
  EXPECT_EQ(table.Last("steps"), 2000);
  EXPECT_EQ(table.Last("episodes"), 1);
  EXPECT_EQ(table.Last("updates_worker"), 1500);
  EXPECT_EQ(table.Last("return_mean100"), -6.0);
  EXPECT_EQ(table.Last("eval_success"), 1.0);
  EXPECT_EQ(table.Last("lambda"), 0.25);
  EXPECT_EQ(table.Last("weights_version"), 3);
  EXPECT_EQ(table.Last("replay_size"), 1800);
}

TEST_F(RecorderTest, AProgressRowCountsTheCpuTimeTheLearnerSpentSinceItsClockStarted) {
  Recorder dut(dir_.string(), task_, 1);
  dut.StartClock(0, 0);
  rl::LearnerMetrics metrics;
  dut.WriteProgress(metrics, 1, 0);
  // 0.2 s of this thread's work: the process's CPU time grows by about that much
  const double from = ProcessCpuSeconds();
  volatile double sink = 0;
  while (ProcessCpuSeconds() - from < 0.2) sink = sink + 1;
  metrics.steps = 100;
  dut.WriteProgress(metrics, 2, 100);
  const std::vector<double> cpu = CsvTable::Read(File("progress.csv")).Numbers("learner_cpu_s");
  ASSERT_EQ(cpu.size(), 2u);
  EXPECT_GE(cpu[0], 0.0);
  EXPECT_LT(cpu[0], 1.0);  // from the clock's start: nothing was done before the first row
  EXPECT_GE(cpu[1] - cpu[0], 0.2);
}

TEST_F(RecorderTest, ACheckpointedRecorderContinuesItsOpenEpisodes) {
  std::stringstream saved;
  {
    Recorder dut(dir_.string(), task_, 1);
    dut.TrackEpisodes(Chunk(0, {1, 1}, {1}, 0), 2);    // one whole episode
    dut.TrackEpisodes(Chunk(0, {2, 2, 2}, {}, 0), 5);  // and one open
    BinaryWriter writer(&saved);
    dut.SaveTotals(writer);
    writer.Write<int64_t>(42);  // the learner's own field between the two parts
    dut.SaveOpenEpisodes(writer);
    writer.Check();
  }
  Recorder resumed(dir_.string(), task_, 1);
  BinaryReader reader(&saved);
  resumed.LoadTotals(reader);
  EXPECT_EQ(reader.Read<int64_t>(), 42);
  resumed.LoadOpenEpisodes(reader);
  EXPECT_EQ(resumed.episodes(), 1);
  resumed.TrackEpisodes(Chunk(0, {2}, {0}, 0), 6);  // the open episode ends: 4 steps, return 8
  resumed.Flush();
  const CsvTable table = CsvTable::Read(File("episodes.csv"));
  ASSERT_EQ(table.rows().size(), 2u);
  EXPECT_EQ(table.Last("return"), 8.0);
  EXPECT_EQ(table.Last("length"), 4.0);
  EXPECT_EQ(resumed.episodes(), 2);
}

TEST_F(RecorderTest, RowsAfterTheCheckpointsStepAreMovedAside) {
  {
    Recorder dut(dir_.string(), task_, 1);
    dut.TrackEpisodes(Chunk(0, {1}, {0}, 0), 100);
    dut.TrackEpisodes(Chunk(0, {1}, {0}, 0), 300);
    dut.Flush();
  }
  Recorder resumed(dir_.string(), task_, 1);
  EXPECT_EQ(resumed.SupersedeAfter(200), 1);
  EXPECT_EQ(CsvTable::Read(File("episodes.csv")).rows().size(), 1u);
  EXPECT_EQ(CsvTable::Read(File("episodes.superseded.csv")).Last("steps"), 300);
}

TEST_F(RecorderTest, TransportCsvIsTheActorTablesRows) {
  Recorder dut(dir_.string(), task_, 1);
  dut.WriteTransport(55, {"actor", "chunks"}, {{"0", "12"}, {"1", "7"}});
  const CsvTable table = CsvTable::Read(File("transport.csv"));
  EXPECT_EQ(table.header(), (std::vector<std::string>{"actor", "chunks", "learner_incarnation"}));
  ASSERT_EQ(table.rows().size(), 2u);
  EXPECT_EQ(table.rows()[1], (std::vector<std::string>{"1", "7", "55"}));
}

TEST_F(RecorderTest, TransportCsvKeepsEverySegmentsRowsAndProgressItsWallTime) {
  {
    // a file of a learner from before the segment column, then one segment of this build
    std::ofstream(File("transport.csv")) << "actor,chunks\n0,4\n";
    Recorder first(dir_.string(), task_, 1);
    first.WriteTransport(11, {"actor", "chunks", "lost"}, {{"0", "150", "2"}});
  }
  {
    // the first segment's progress: 40.5 s of learner wall time by step 1000
    std::ofstream progress(File("progress.csv"));
    std::string header, row;
    for (const std::string& column : ProgressColumns()) {
      header += (header.empty() ? "" : ",") + column;
      row += std::string(row.empty() ? "" : ",") + (column == "steps"           ? "1000"
                                                    : column == "wall_s"        ? "40.5"
                                                    : column == "learner_cpu_s" ? "12.5"
                                                                                : "0");
    }
    progress << header << "\n" << row << "\n";
  }
  Recorder dut(dir_.string(), task_, 1);
  dut.SupersedeAfter(1000);
  dut.WriteTransport(22, {"actor", "chunks", "lost"}, {{"0", "250", "0"}, {"1", "3", "1"}});
  const CsvTable table = CsvTable::Read(File("transport.csv"));
  ASSERT_EQ(table.rows().size(), 4u);
  EXPECT_EQ(table.rows()[0], (std::vector<std::string>{"0", "4", "", ""}));
  EXPECT_EQ(table.rows()[1], (std::vector<std::string>{"0", "150", "2", "11"}));
  EXPECT_EQ(table.rows()[2], (std::vector<std::string>{"0", "250", "0", "22"}));
  double chunks = 0;
  for (double c : table.Numbers("chunks")) chunks += c;
  EXPECT_EQ(chunks, 4 + 150 + 250 + 3);
  EXPECT_EQ(table.Numbers("lost")[1] + table.Numbers("lost")[3], 3.0);
  dut.StartClock(1000, 0);
  rl::LearnerMetrics metrics;
  metrics.steps = 1100;
  dut.WriteProgress(metrics, 1, 100);
  // the second segment's wall and CPU time go on from the first's, not from 0
  EXPECT_GE(*CsvTable::Read(File("progress.csv")).Last("wall_s"), 40.5);
  EXPECT_GE(*CsvTable::Read(File("progress.csv")).Last("learner_cpu_s"), 12.5);
  EXPECT_EQ(CsvTable::Read(File("progress.csv")).rows().size(), 2u);
}

TEST_F(RecorderTest, TransportCsvPadsTheHostAndLastHeardOfSegmentsFromBeforeThem) {
  // a segment of a learner from before learner_incarnation, one from before host and
  // last_heard_s (the committed results' files are of the first kind), then this build's
  std::ofstream(File("transport.csv")) << "actor,incarnation,chunks,lost\n"
                                       << "0,7,40,1\nunattributed,,0,0\n";
  {
    Recorder second(dir_.string(), task_, 1);
    second.WriteTransport(11, {"actor", "incarnation", "chunks", "lost"},
                          {{"0", "7", "60", "0"}, {"unattributed", "", "0", "0"}});
  }
  const std::vector<std::string> columns = {"actor", "incarnation", "chunks",
                                            "lost",  "host",        "last_heard_s"};
  Recorder dut(dir_.string(), task_, 1);
  dut.WriteTransport(22, columns,
                     {{"0", "7", "5", "0", "learner-host", "1700000003.250"},
                      {"1", "9", "8", "2", "actor-host, rack 2", "1700000004.000"},
                      {"unattributed", "", "0", "0", "learner-host", "1700000005.000"}});
  const CsvTable table = CsvTable::Read(File("transport.csv"));
  EXPECT_EQ(table.header(),
            (std::vector<std::string>{"actor", "incarnation", "chunks", "lost", "host",
                                      "last_heard_s", "learner_incarnation"}));
  ASSERT_EQ(table.rows().size(), 7u);
  EXPECT_EQ(table.rows()[0], (std::vector<std::string>{"0", "7", "40", "1", "", "", ""}));
  EXPECT_EQ(table.rows()[2], (std::vector<std::string>{"0", "7", "60", "0", "", "", "11"}));
  EXPECT_EQ(table.rows()[4],
            (std::vector<std::string>{"0", "7", "5", "0", "learner-host", "1700000003.250", "22"}));
  // a host's name holding a comma is quoted, and reads back whole
  EXPECT_EQ(table.rows()[5][4], "actor-host, rack 2");
  EXPECT_EQ(table.Numbers("last_heard_s")[6], 1700000005.0);
  double chunks = 0;
  for (double c : table.Numbers("chunks")) chunks += c;
  EXPECT_EQ(chunks, 40 + 60 + 5 + 8);

  // and the next segment reads this one's back as it wrote them
  Recorder next(dir_.string(), task_, 1);
  next.WriteTransport(33, columns, {});
  const CsvTable again = CsvTable::Read(File("transport.csv"));
  ASSERT_EQ(again.rows().size(), 7u);
  EXPECT_EQ(again.rows(), table.rows());
}

}  // namespace
}  // namespace cher::learner
