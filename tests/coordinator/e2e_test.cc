// Tests coordinator/ end to end with the real cher-learner and cher-actor on point-maze, inside a
// private network namespace (LCM traffic never leaves it). Skipped, saying so, until the runtime
// (actor/, learner/) and the environments have merged and build/bin/cher-learner exists.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>

#include <nlohmann/json.hpp>

#include "common/util/csv.h"
#include "tests/coordinator/real_runtime.h"
#include "tests/coordinator/test_support.h"

namespace {

namespace fs = std::filesystem;
using cher::CsvTable;
using cher::coordinator::testing::kBin;
using cher::coordinator::testing::Launch;
using cher::coordinator::testing::ReadFile;
using cher::coordinator::testing::RunningPid;
using cher::coordinator::testing::TempDir;
using cher::coordinator::testing::WaitExit;
using cher::coordinator::testing::WaitUntil;
using nlohmann::json;

TEST(E2eTest, SmokeSweepGivesFourFinishedRuns) {
  SKIP_WITHOUT_RUNTIME();
  TempDir dir;
  const fs::path sweep = dir.path() / "smoke";
  const pid_t pid = Launch(kBin.string() +
                               "/cher-coordinator sweep " CHER_SOURCE_DIR
                               "/configs/sweeps/smoke.toml --max-parallel 2 --out " +
                               sweep.string(),
                           dir.path() / "sweep.log");
  const int code = WaitExit(pid, 280);
  ASSERT_EQ(code, 0) << ReadFile(dir.path() / "sweep.log");
  const CsvTable results = CsvTable::Read((sweep / "results.csv").string());
  ASSERT_EQ(results.rows().size(), 4u) << ReadFile(sweep / "results.csv");
  for (double steps : results.Numbers("steps")) EXPECT_GE(steps, 4000.0);
  for (double success : results.Numbers("eval_success")) EXPECT_TRUE(std::isfinite(success));
  EXPECT_TRUE(fs::exists(sweep / "report" / "README.md"));
}

TEST(E2eTest, KilledActorAndLearnerAreRestartedAndTheRunFinishes) {
  SKIP_WITHOUT_RUNTIME();
  TempDir dir;
  const fs::path out = dir.path() / "runs";
  const pid_t pid = Launch(kBin.string() +
                               "/cher-coordinator train --env point-maze --algo cher --steps 12000 "
                               "--actors 2 --set exploration.random_steps=500 --set "
                               "algo.learning_starts=500 --set learner.checkpoint_every_steps=1000 "
                               "--set eval.every_steps=2000 --set eval.episodes=2 --out " +
                               out.string(),
                           dir.path() / "train.log");
  fs::path run;
  ASSERT_TRUE(WaitUntil(
      [&] {
        std::error_code ec;
        for (const auto& entry : fs::directory_iterator(out, ec)) run = entry.path();
        return !run.empty() && RunningPid(run, "actor-0") != 0;
      },
      60))
      << ReadFile(dir.path() / "train.log");
  ASSERT_TRUE(WaitUntil(
      [&] { return CsvTable::Read((run / "progress.csv").string()).rows().size() >= 2; }, 120));
  // the run is long enough (≈ 15 s at 800 steps/s) that both are still running; a pid of 0 would
  // signal this test's own process group
  const pid_t actor = RunningPid(run, "actor-0");
  ASSERT_GT(actor, 0) << "the run ended before the actor could be killed";
  ASSERT_EQ(::kill(actor, SIGKILL), 0);
  ASSERT_TRUE(WaitUntil([&] { return fs::exists(run / "checkpoints" / "latest.ckpt"); }, 120));
  const pid_t learner = RunningPid(run, "learner");
  ASSERT_GT(learner, 0) << "the run ended before the learner could be killed";
  ASSERT_EQ(::kill(learner, SIGKILL), 0);
  const int code = WaitExit(pid, 240);
  ASSERT_EQ(code, 0) << ReadFile(dir.path() / "train.log");
  const json summary = json::parse(ReadFile(run / "summary.json"));
  EXPECT_GE(summary["restarts"]["actor-0"].get<int>(), 1);
  EXPECT_GE(summary["restarts"]["learner"].get<int>(), 1);
  EXPECT_GE(summary["steps"].get<double>(), 12000.0);
}

}  // namespace
