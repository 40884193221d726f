// Tests coordinator/status.cc's listing of the actors a run's learner hears and
// coordinator/run_files.cc's transport totals, on synthetic run directories whose transport.csv
// holds rows of this build (host, last_heard_s) beside rows of learner segments from before them
// (and one committed under results/, from before them all).
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/config/run_config.h"
#include "common/util/csv.h"
#include "coordinator/run_files.h"
#include "coordinator/status.h"
#include "tests/coordinator/test_support.h"

namespace cher::coordinator {
namespace {

namespace fs = std::filesystem;
using testing::ReadFile;
using testing::TempDir;
using testing::WriteFile;

// a live run's directory as the learner leaves it (config and a progress row), no transport.csv
void WriteRun(const fs::path& run) {
  fs::create_directories(run);
  WriteFile(run / "config.toml",
            "[run]\nenv = \"point-maze\"\nalgo = \"cher\"\nsteps = 1000\nseed = 0\nrun_id = "
            "\"point-maze-cher-s0-bbbbbb\"\n[eval]\nevery_steps = 250\n");
  WriteFile(run / "progress.csv", "steps,return_mean100,lambda,q_worker\n250,-9,0.01,-4\n");
}

// transport.csv of a run resumed once: the first learner segment's rows from before host and
// last_heard_s, the second's with them, written at 1700000100 on the learner's clock
const char* const kTransport =
    "actor,incarnation,chunks,lost,learner_incarnation\n"
    "0,7,40,1,11\n"
    "unattributed,,0,0,11\n";
const char* const kTransportNow =
    "actor,incarnation,chunks,lost,host,last_heard_s,learner_incarnation\n"
    "0,7,40,1,,,11\n"
    "unattributed,,0,0,,,11\n"
    "0,7,60,2,learner-host,1700000097.000,22\n"
    "1,9,25,0,actor-host-a,1700000090.400,22\n"
    "2,5,0,0,,,22\n"
    "unattributed,,0,3,learner-host,1700000100.000,22\n";

// the lines of `text` from the one holding `from` on
std::vector<std::string> LinesFrom(const std::string& text, const std::string& from) {
  std::vector<std::string> lines;
  std::istringstream in(text.substr(std::min(text.find(from), text.size())));
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// what `status RUN` prints for one run directory
std::string StatusOf(const fs::path& run) {
  std::ostringstream out;
  EXPECT_EQ(PrintStatus(run.string(), out), 1);
  return out.str();
}

TEST(StatusActorsTest, ARunDirectoryListsEveryActorIncarnationItsLearnerHearsAfterItsRunLine) {
  TempDir dir;
  const fs::path run = dir.path() / "run";
  WriteRun(run);
  // no transport.csv yet: the listing is the run's line alone
  const std::string before = StatusOf(run);
  EXPECT_EQ(before.find("actors heard"), std::string::npos) << before;

  WriteFile(run / "transport.csv", kTransportNow);
  // written a minute ago: "last seen" is the learner's clock's difference plus the file's age
  fs::last_write_time(run / "transport.csv",
                      fs::file_time_type::clock::now() - std::chrono::seconds(60));
  std::ostringstream out;
  ASSERT_EQ(PrintStatus(run.string(), out), 1);
  const std::string text = out.str();
  // what it printed before comes first, unchanged
  ASSERT_EQ(text.substr(0, before.size()), before);
  const std::vector<std::string> lines = LinesFrom(text, "actors heard");
  ASSERT_EQ(lines.size(), 5u) << text;
  EXPECT_EQ(
      lines[0].find("actors heard by the learner on learner-host (transport.csv, written 1m0"), 0u)
      << lines[0];
  EXPECT_NE(lines[1].find("last seen"), std::string::npos) << lines[1];
  // actor 0's incarnation 7 over both segments: 100 chunks, 3 lost, heard 3 s before the write
  EXPECT_NE(lines[2].find("learner-host "), std::string::npos) << lines[2];
  EXPECT_EQ(lines[2].find("(remote)"), std::string::npos) << lines[2];
  EXPECT_NE(lines[2].find(" 0 "), std::string::npos) << lines[2];
  EXPECT_NE(lines[2].find(" 7 "), std::string::npos) << lines[2];
  EXPECT_NE(lines[2].find(" 100 "), std::string::npos) << lines[2];
  EXPECT_NE(lines[2].find(" 3 "), std::string::npos) << lines[2];
  EXPECT_TRUE(lines[2].find("1m03s ago") != std::string::npos ||
              lines[2].find("1m04s ago") != std::string::npos)
      << lines[2];
  // actor 1 on another host: remote, heard 9.6 s before the write
  EXPECT_NE(lines[3].find("actor-host-a (remote)"), std::string::npos) << lines[3];
  EXPECT_NE(lines[3].find(" 25 "), std::string::npos) << lines[3];
  EXPECT_TRUE(lines[3].find("1m10s ago") != std::string::npos ||
              lines[3].find("1m11s ago") != std::string::npos)
      << lines[3];
  // actor 2 only the inbox's rejections name: neither host nor time
  EXPECT_EQ(lines[4].find("  -"), 0u) << lines[4];
  EXPECT_EQ(lines[4].substr(lines[4].size() - 1), "-") << lines[4];

  // a directory of runs lists its runs only
  std::ostringstream runs;
  ASSERT_EQ(PrintStatus(dir.path().string(), runs), 1);
  EXPECT_EQ(runs.str().find("actors heard"), std::string::npos) << runs.str();
}

TEST(StatusActorsTest, ATransportCsvFromBeforeHostsAndTimesIsListedWithDashes) {
  TempDir dir;
  const fs::path run = dir.path() / "run";
  WriteRun(run);
  WriteFile(run / "pids.json", "{\"host\": \"coordinator-host\"}");
  // a committed run's file: no learner_incarnation, host or last_heard_s
  const fs::path committed = fs::path(CHER_SOURCE_DIR) / "results" / "paper-ant-four-rooms" /
                             "ant-four-rooms-hrl-s0-1ce3d1" / "transport.csv";
  ASSERT_TRUE(fs::exists(committed)) << committed;
  fs::copy_file(committed, run / "transport.csv");
  std::ostringstream out;
  ASSERT_EQ(PrintStatus(run.string(), out), 1);
  const std::vector<std::string> lines = LinesFrom(out.str(), "actors heard");
  ASSERT_EQ(lines.size(), 4u) << out.str();
  // the learner's host is then pids.json's
  EXPECT_EQ(lines[0].find("actors heard by the learner on coordinator-host"), 0u) << lines[0];
  EXPECT_NE(lines[2].find("633864968385053197"), std::string::npos) << lines[2];
  EXPECT_NE(lines[2].find(" 14999 "), std::string::npos) << lines[2];
  EXPECT_EQ(lines[2].find("  -"), 0u) << lines[2];
  EXPECT_EQ(lines[2].substr(lines[2].size() - 1), "-") << lines[2];
  EXPECT_NE(lines[3].find("8060619382417255675"), std::string::npos) << lines[3];
}

TEST(StatusActorsTest, ATransportCsvWithOnlyTheUnattributedRowSaysNoneYet) {
  TempDir dir;
  const fs::path run = dir.path() / "run";
  WriteRun(run);
  WriteFile(run / "transport.csv",
            "actor,incarnation,chunks,lost,host,last_heard_s,learner_incarnation\n"
            "unattributed,,0,0,learner-host,1700000100.000,22\n");
  std::ostringstream out;
  ASSERT_EQ(PrintStatus(run.string(), out), 1);
  const std::vector<std::string> lines = LinesFrom(out.str(), "actors heard");
  ASSERT_EQ(lines.size(), 1u) << out.str();
  EXPECT_NE(lines[0].find("): none yet"), std::string::npos) << lines[0];
}

TEST(StatusTest, ARunWhoseWorkerCriticLeftItsBoundIsSaidToHaveDiverged) {
  // CHER's worker rewards are <= 0: a q_worker of +5 at step 500 is past its bound 0
  TempDir dir;
  const fs::path run = dir.path() / "point-maze-cher-s0-bbbbbb";
  WriteRun(run);
  const std::string before = StatusOf(run);
  EXPECT_EQ(before.find("diverged"), std::string::npos) << before;
  WriteFile(run / "progress.csv",
            "steps,return_mean100,lambda,q_worker\n250,-9,0.01,-4\n500,-8,0.01,5\n");
  const std::string after = StatusOf(run);
  EXPECT_NE(after.find("(diverged: q_worker is 5.0 at step 500, beyond its bound 0"),
            std::string::npos)
      << after;
}

TEST(SummaryTransportTest, TotalsSumTheCountsOfEverySegmentAndNeitherHostsNorTimes) {
  TempDir dir;
  const fs::path run = dir.path() / "run";
  WriteRun(run);
  WriteFile(run / "transport.csv", kTransportNow);
  const config::RunConfig config = config::LoadRunConfig((run / "config.toml").string());
  WriteSummaryJson(run.string(), config, 12.5, {}, "steps reached");
  const nlohmann::json summary = nlohmann::json::parse(ReadFile(run / "summary.json"));
  const nlohmann::json& totals = summary["transport"];
  EXPECT_EQ(totals["rows"], 6);
  EXPECT_EQ(totals["chunks"].get<double>(), 40 + 60 + 25);
  EXPECT_EQ(totals["lost"].get<double>(), 1 + 2 + 3);
  EXPECT_EQ(totals["learner_segments"], 2);
  EXPECT_FALSE(totals.contains("host")) << totals.dump();
  EXPECT_FALSE(totals.contains("last_heard_s")) << totals.dump();

  // the same counts without the new columns total the same
  WriteFile(
      run / "transport.csv",
      std::string(kTransport) + "0,7,60,2,22\n1,9,25,0,22\n2,5,0,0,22\nunattributed,,0,3,22\n");
  WriteSummaryJson(run.string(), config, 12.5, {}, "steps reached");
  const nlohmann::json before = nlohmann::json::parse(ReadFile(run / "summary.json"));
  EXPECT_EQ(before["transport"], totals);
}

}  // namespace
}  // namespace cher::coordinator
