// cher-actor --trace (DESIGN.md §5 trajectories/) and the report's figures drawn from it, and
// cher-inspect video: a checkpoint written by the learning core, the real binaries, the real
// point-maze, ring and highway.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/config/run_config.h"
#include "common/rl/checkpoint_file.h"
#include "common/rl/learner_core.h"
#include "tests/integration/test_run.h"

namespace cher::testing {
namespace {
namespace fs = std::filesystem;

const std::string kBin = CHER_BIN_DIR;

// a checkpoint of a freshly initialised learner, as `--trace` finds it in a run
void WriteCheckpoint(const TestRun& run, const std::string& path) {
  rl::LearnerCore core(run.config().algo, config::TaskOf(run.config()));
  std::ostringstream bytes;
  core.Save(bytes, /*with_replay=*/false);
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path, std::ios::binary) << rl::EncodeCheckpoint(bytes.str(), "");
}

std::string Trace(const TestRun& run, int* code, const std::string& extra = "") {
  return RunCommand(kBin + "/cher-actor --trace " + run.run_dir() + " " + extra + " 2>&1", code);
}

nlohmann::json ReadJson(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(TraceTest, PointMazeWritesThePathAndGoalsOfOneEpisodePerTargetDeterministically) {
  TestRun run(SmallPointMazeConfig(1000));
  WriteCheckpoint(run, rl::CheckpointPaths(run.run_dir()).latest);
  int code = -1;
  const std::string out = Trace(run, &code);
  ASSERT_EQ(code, 0) << out;
  const std::string dir = run.run_dir() + "/trajectories";
  const nlohmann::json trace = ReadJson(dir + "/trace.json");
  EXPECT_EQ(trace["env"], "point-maze");
  EXPECT_EQ(trace["algo"], "cher");
  EXPECT_EQ(trace["steps"], 0);
  const auto& episodes = trace["episodes"];
  ASSERT_FALSE(episodes.empty());
  for (const auto& episode : episodes) {
    const CsvRows rows = ReadCsv(dir + "/" + episode["file"].get<std::string>());
    ASSERT_EQ(static_cast<int>(rows.size()), episode["length"].get<int>());
    // the rows are the episode: their rewards add up to its return, the first starts at (0,0)
    double ret = 0;
    int periods = 0;
    for (const auto& row : rows) {
      ret += std::stod(row.at("reward"));
      periods += std::stoi(row.at("period_start"));
      EXPECT_TRUE(std::isfinite(std::stod(row.at("goal_x"))));
    }
    EXPECT_NEAR(ret, episode["return"].get<double>(), 1e-4 * (1 + std::abs(ret)));
    EXPECT_NEAR(std::stod(rows.front().at("x")), 0.0, 0.2);
    EXPECT_NEAR(std::stod(rows.front().at("y")), 0.0, 0.2);
    EXPECT_EQ(std::stoi(rows.front().at("period_start")), 1);
    EXPECT_EQ(periods, (episode["length"].get<int>() + run.config().algo.meta_period - 1) /
                           run.config().algo.meta_period);
    EXPECT_EQ(episode["periods"].get<int>(), periods);
    // within a period the goal in the plane stays put (h carries it); each period ends where the
    // next begins, the last at "end": the trace's mean miss is the distance to those
    double miss = 0;
    size_t start = 0;
    for (size_t i = 1; i <= rows.size(); ++i) {
      if (i < rows.size() && std::stoi(rows[i].at("period_start")) == 0) {
        EXPECT_NEAR(std::stod(rows[i].at("goal_x")), std::stod(rows[start].at("goal_x")), 1e-3);
        EXPECT_NEAR(std::stod(rows[i].at("goal_y")), std::stod(rows[start].at("goal_y")), 1e-3);
        continue;
      }
      const double end_x =
          i < rows.size() ? std::stod(rows[i].at("x")) : episode["end"][0].get<double>();
      const double end_y =
          i < rows.size() ? std::stod(rows[i].at("y")) : episode["end"][1].get<double>();
      miss += std::hypot(std::stod(rows[start].at("goal_x")) - end_x,
                         std::stod(rows[start].at("goal_y")) - end_y);
      start = i;
    }
    EXPECT_NEAR(miss / periods, episode["goal_miss_mean"].get<double>(), 1e-3);
  }
  const CsvRows layout = ReadCsv(dir + "/layout.csv");
  int walls = 0, targets = 0;
  for (const auto& row : layout) {
    walls += row.at("kind") == "wall";
    targets += row.at("kind") == "target";
  }
  EXPECT_GT(walls, 3);
  EXPECT_EQ(targets, static_cast<int>(episodes.size()));

  // the same checkpoint traces the same episodes, byte for byte
  const std::string first = ReadText(dir + "/" + episodes[0]["file"].get<std::string>());
  ASSERT_EQ(Trace(run, &code, "--trace-out " + run.run_dir() + "/again").empty(), false);
  ASSERT_EQ(code, 0);
  EXPECT_EQ(ReadText(run.run_dir() + "/again/" + episodes[0]["file"].get<std::string>()), first);

  // the report draws the goal-trajectory figure from them
  const std::string report =
      RunCommand(kBin + "/cher-coordinator report " + run.run_dir() + " 2>&1", &code);
  ASSERT_EQ(code, 0) << report;
  EXPECT_TRUE(fs::exists(run.run_dir() + "/report/goal_trajectories.png")) << report;
  EXPECT_NE(ReadText(run.run_dir() + "/report/README.md").find("goal_trajectories.png"),
            std::string::npos);
}

TEST(TraceTest, ADamagedNewestCheckpointFallsBackAndNoneGoodIsAnError) {
  TestRun run(SmallPointMazeConfig(1000));
  const rl::CheckpointPaths paths(run.run_dir());
  int code = -1;
  std::string out = Trace(run, &code);
  EXPECT_EQ(code, 1);
  EXPECT_NE(out.find("no usable checkpoint"), std::string::npos) << out;

  WriteCheckpoint(run, paths.previous);
  WriteCheckpoint(run, paths.latest);
  {
    std::fstream f(paths.latest, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(200);
    f.put('\x5a');
  }
  out = Trace(run, &code);
  EXPECT_EQ(code, 0) << out;
  EXPECT_NE(out.find("previous.ckpt"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(paths.latest)) << "a trace reads checkpoints, never moves them";
}

TEST(TraceTest, RingWritesTheSpaceTimeOfThePolicyBesideTheAllHumanRing) {
  TestRun run(
      "[run]\nenv = \"ring\"\nalgo = \"hrl\"\nseed = 3\nsteps = 1000\n"
      "[algo.worker]\nhidden = [32, 32]\n[algo.manager]\nhidden = [32, 32]\n");
  WriteCheckpoint(run, rl::CheckpointPaths(run.run_dir()).latest);
  int code = -1;
  const std::string out = Trace(run, &code, "--space-time-every 10");
  ASSERT_EQ(code, 0) << out;
  const std::string dir = run.run_dir() + "/trajectories";
  const nlohmann::json trace = ReadJson(dir + "/trace.json");
  ASSERT_EQ(trace["episodes"].size(), 2u);
  for (const auto& episode : trace["episodes"]) {
    const CsvRows rows = ReadCsv(dir + "/" + episode["file"].get<std::string>());
    const int vehicles = static_cast<int>(episode["info"]["vehicles"].get<double>());
    ASSERT_EQ(vehicles, 22);
    // every 10th of the episode's steps, every vehicle, one of them the controlled one
    const int samples = (episode["length"].get<int>() + 9) / 10;
    EXPECT_EQ(static_cast<int>(rows.size()), samples * vehicles);
    int controlled = 0;
    for (const auto& row : rows) controlled += std::stoi(row.at("controlled"));
    EXPECT_EQ(controlled, samples);
    EXPECT_EQ(episode["seed"], trace["episodes"][0]["seed"]) << "both on the same episode";
  }
  EXPECT_EQ(trace["episodes"][1]["all_human"], true);
  const std::string report =
      RunCommand(kBin + "/cher-coordinator report " + run.run_dir() + " 2>&1", &code);
  ASSERT_EQ(code, 0) << report;
  EXPECT_TRUE(fs::exists(run.run_dir() + "/report/space_time.png")) << report;
}

TEST(TraceTest, HighwayWritesTheSpaceTimeOfThePolicyBesideTheAllHumanHighway) {
  // a short episode on a road already filled by the inflow: 60 actions after 600 SUMO steps
  TestRun run(
      "[run]\nenv = \"highway\"\nalgo = \"cher\"\nseed = 2\nsteps = 1000\n"
      "[env]\nhorizon = 60\n[env.params]\nwarmup_steps = 600\n"
      "[algo.worker]\nhidden = [32, 32]\n[algo.manager]\nhidden = [32, 32]\n");
  WriteCheckpoint(run, rl::CheckpointPaths(run.run_dir()).latest);
  int code = -1;
  const std::string out = Trace(run, &code, "--space-time-every 4");
  ASSERT_EQ(code, 0) << out;
  const std::string dir = run.run_dir() + "/trajectories";
  const nlohmann::json trace = ReadJson(dir + "/trace.json");
  EXPECT_EQ(trace["env"], "highway");
  EXPECT_EQ(trace["road"]["length_m"].get<double>(), 2800.0);
  ASSERT_EQ(trace["episodes"].size(), 2u);
  EXPECT_EQ(trace["episodes"][0]["file"], "final-space-time.csv");
  EXPECT_EQ(trace["episodes"][0]["all_human"], false);
  EXPECT_EQ(trace["episodes"][1]["file"], "final-space-time-human.csv");
  EXPECT_EQ(trace["episodes"][1]["all_human"], true);
  for (const auto& episode : trace["episodes"]) {
    EXPECT_EQ(episode["seed"], trace["episodes"][0]["seed"]) << "both on the same episode";
    ASSERT_EQ(episode["length"].get<int>(), 60);
    const double mean_speed = episode["info"]["episode_speed_mean_mps"].get<double>();
    EXPECT_GT(mean_speed, 0.0);
    EXPECT_LE(mean_speed, 30.0);
    const CsvRows rows = ReadCsv(dir + "/" + episode["file"].get<std::string>());
    // every 4th action's state (15 of 60), every vehicle on the road then: the times are 4 actions
    // of 3 SUMO steps of 0.4 s apart, and the vehicles' positions lie on the road
    std::vector<double> times;
    int controlled = 0;
    for (const auto& row : rows) {
      const double t = std::stod(row.at("time_s"));
      if (times.empty() || times.back() != t) times.push_back(t);
      const double x = std::stod(row.at("position_m"));
      EXPECT_GE(x, 0.0);
      EXPECT_LE(x, 2800.0 + 1.0);
      controlled += std::stoi(row.at("controlled"));
    }
    ASSERT_EQ(times.size(), 15u);
    EXPECT_NEAR(times[0], 600 * 0.4 + 3 * 0.4, 1e-6);
    for (size_t i = 1; i < times.size(); ++i) EXPECT_NEAR(times[i] - times[i - 1], 4.8, 1e-6);
    EXPECT_GT(rows.size(), 15u * 20) << "the inflow fills the road in the warm-up";
    EXPECT_GT(controlled, 0) << "1 in 12 vehicles is controlled";
  }
  // the all-human episode is not the policy's (its controlled vehicles drive otherwise)
  EXPECT_NE(ReadText(dir + "/final-space-time.csv"), ReadText(dir + "/final-space-time-human.csv"));

  const std::string report =
      RunCommand(kBin + "/cher-coordinator report " + run.run_dir() + " 2>&1", &code);
  ASSERT_EQ(code, 0) << report;
  EXPECT_TRUE(fs::exists(run.run_dir() + "/report/space_time.png")) << report;
  const std::string gp = ReadText(run.run_dir() + "/report/space_time.gp");
  EXPECT_NE(gp.find("set ylabel 'position along the highway (m)'"), std::string::npos) << gp;
  EXPECT_NE(gp.find("set yrange [0:2800]"), std::string::npos) << gp;
  EXPECT_NE(gp.find("set cbrange [0:30]"), std::string::npos) << gp;
  // the all-human panel first, then the policy's, each titled with its mean speed
  const size_t human = gp.find("set title 'all human, same episode (mean speed ");
  const size_t policy = gp.find("(step 0; mean speed ");
  ASSERT_NE(human, std::string::npos) << gp;
  ASSERT_NE(policy, std::string::npos) << gp;
  EXPECT_LT(human, policy);
  EXPECT_NE(ReadText(run.run_dir() + "/report/README.md").find("space_time.png"),
            std::string::npos);
}

// `cher-inspect video`, through the cher-actor --video it runs: the encoded files are what their
// extensions say (ffmpeg's own probe counts the frames), and wrong requests are refused plainly
TEST(VideoTest, APointMazeEpisodeBecomesAnMp4AGifAndAStill) {
  TestRun run(SmallPointMazeConfig(1000));
  WriteCheckpoint(run, rl::CheckpointPaths(run.run_dir()).latest);
  const std::string dir = run.run_dir() + "/video";
  fs::create_directories(dir);
  int code = -1;
  for (const std::string file : {"episode.mp4", "episode.gif", "last.png"}) {
    const std::string out =
        RunCommand(kBin + "/cher-inspect video " + run.run_dir() + " --out " + dir + "/" + file +
                       " --target 4,4 --max-steps 12 --width 64 --height 48 2>&1",
                   &code);
    ASSERT_EQ(code, 0) << out;
    EXPECT_NE(out.find("12 frames"), std::string::npos) << out;
    EXPECT_NE(out.find("target (4, 4)"), std::string::npos) << out;
  }
  const std::string frames = RunCommand(
      "ffprobe -v error -count_frames -show_entries stream=nb_read_frames,width,height -of "
      "csv=p=0 " +
          dir + "/episode.mp4",
      &code);
  ASSERT_EQ(code, 0) << frames;
  EXPECT_EQ(frames, "64,48,12\n");
  EXPECT_EQ(ReadText(dir + "/episode.gif").substr(0, 6), "GIF89a");
  EXPECT_EQ(ReadText(dir + "/last.png").substr(1, 3), "PNG");
}

TEST(VideoTest, AWrongTargetAnUnknownFormatAndARingRunAreRefused) {
  TestRun run(SmallPointMazeConfig(1000));
  WriteCheckpoint(run, rl::CheckpointPaths(run.run_dir()).latest);
  int code = -1;
  std::string out = RunCommand(kBin + "/cher-inspect video " + run.run_dir() + " --out " +
                                   run.run_dir() + "/a.mp4 --target 3,3 2>&1",
                               &code);
  EXPECT_EQ(code, 1);
  EXPECT_NE(out.find("--target 3,3 is not an evaluation target of point-maze; its targets: 4,0 "
                     "4,4 0,4"),
            std::string::npos)
      << out;
  out = RunCommand(
      kBin + "/cher-inspect video " + run.run_dir() + " --out " + run.run_dir() + "/a.avi 2>&1",
      &code);
  EXPECT_EQ(code, 1);
  EXPECT_NE(out.find("the extension must be .mp4, .gif or .png"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(run.run_dir() + "/a.avi"));
  TestRun ring("[run]\nenv = \"ring\"\nalgo = \"hrl\"\nseed = 3\nsteps = 1000\n");
  out = RunCommand(
      kBin + "/cher-inspect video " + ring.run_dir() + " --out " + ring.run_dir() + "/a.mp4 2>&1",
      &code);
  EXPECT_EQ(code, 1);
  EXPECT_NE(out.find("--video films the MuJoCo tasks; ring is a traffic task"), std::string::npos)
      << out;
  EXPECT_NE(out.find("the space-time diagram, which `cher-actor --trace RUN` records"),
            std::string::npos)
      << out;
}

}  // namespace
}  // namespace cher::testing
