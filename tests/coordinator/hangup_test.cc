// Tests common/util/process.cc's SIGHUP as a stop, through coordinator/train.cc with real
// processes (the fake runtime): a coordinator whose terminal closed stops its run as Ctrl-C does,
// and pids.json records why.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "coordinator/train.h"
#include "tests/coordinator/test_support.h"

namespace cher::coordinator {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::PointSpec;
using testing::ProcessGone;
using testing::ReadFile;
using testing::TempDir;
using testing::WaitUntil;

TEST(HangupTest, AHangupStopsTheRunUnfinishedWithItsStopReasonRecorded) {
  // whatever started this test (nohup), the coordinator here meets SIGHUP's default
  ::signal(SIGHUP, SIG_DFL);
  TempDir dir;
  testing::MakeFakeBin(dir.path() / "bin");
  ::setenv("CHER_CONFIGS_DIR", CHER_SOURCE_DIR "/configs", 1);
  ::setenv("CHER_FAKE_ROWS", "40", 1);
  ::setenv("CHER_FAKE_ROW_MS", "100", 1);
  TrainRequest request;
  request.env = "point-maze";
  request.algo = "cher";
  request.steps = 1000;
  request.actors = 1;
  request.sets = {
      "eval.every_steps=200", "eval.episodes=3",
      "run.lcm_url=\"udpm://239.255.76.67:" + std::to_string(testing::TestBasePort()) + "?ttl=0\""};
  TrainOptions options;
  options.out = (dir.path() / "runs").string();
  options.bin_dir = (dir.path() / "bin").string();
  options.port_lock_dir = (dir.path() / "ports").string();
  options.progress_s = 0.2;
  options.stop_grace_s = 2;
  options.run_id = "point-maze-cher-s0-00000e";
  const fs::path run = fs::path(options.out) / options.run_id;
  std::ostringstream out, err;
  TrainResult result;
  std::thread coordinator([&] { result = Train(request, options, PointSpec, out, err); });
  // pids.json is first written inside the supervision loop, once the stop signals are handled
  pid_t learner = 0;
  WaitUntil(
      [&] {
        try {
          const json pids = json::parse(ReadFile(run / "pids.json"));
          for (const json& p : pids["processes"]) {
            if (p["name"] == "learner" && p["running"]) learner = p["pid"];
          }
        } catch (const json::exception&) {
        }
        return learner != 0;
      },
      10.0);
  // without a learner there is nothing to stop: the run ends by itself, told below
  EXPECT_GT(learner, 0) << "no learner in " << run / "pids.json";
  if (learner > 0) {
    EXPECT_EQ(::kill(::getpid(), SIGHUP), 0);
  }
  coordinator.join();
  ::unsetenv("CHER_FAKE_ROWS");
  ::unsetenv("CHER_FAKE_ROW_MS");
  EXPECT_EQ(result.exit_code, 1) << err.str();
  EXPECT_NE(err.str().find("interrupted"), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("--resume " + run.string()), std::string::npos) << err.str();
  EXPECT_FALSE(fs::exists(run / "summary.json"));
  EXPECT_TRUE(ProcessGone(learner));
  const json pids = json::parse(ReadFile(run / "pids.json"));
  EXPECT_EQ(pids.value("stop_reason", ""), "interrupted");
  for (const json& p : pids["processes"]) EXPECT_FALSE(p["running"].get<bool>()) << p;
}

}  // namespace
}  // namespace cher::coordinator
