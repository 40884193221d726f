// Tests what a run leaves as evidence, with the real runtime on point-maze inside a private
// network namespace: its kept policy (policy.ckpt) and what stands on it alone (evaluate, video,
// transfer), the common final evaluation, and a run stopped, resumed and its eval actor killed
// that is still evaluated exactly on its grid and counted over every segment.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <set>

#include <nlohmann/json.hpp>

#include "common/rl/policy_file.h"
#include "common/util/csv.h"
#include "tests/coordinator/real_runtime.h"
#include "tests/coordinator/test_support.h"
#include "tests/integration/eval_log.h"

namespace cher::coordinator {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::kBin;
using testing::Launch;
using testing::ReadFile;
using testing::RunningPid;
using testing::TempDir;
using testing::WaitExit;
using testing::WaitUntil;
using testing::WriteFile;

// a point-maze run small enough for the suite: (32, 32) networks, learning from step 500,
// evaluated every 1 500 steps on 2 episodes per target, checkpointed every 500
std::string SmallRun(const std::string& algo, int seed, int steps) {
  return kBin.string() + "/cher-coordinator train --env point-maze --algo " + algo + " --seed " +
         std::to_string(seed) + " --steps " + std::to_string(steps) +
         " --actors 2 --set exploration.random_steps=500 --set algo.learning_starts=500"
         " --set eval.every_steps=1500 --set eval.episodes=2 --set algo.worker.hidden=[32,32]"
         " --set algo.manager.hidden=[32,32] --set learner.threads=1"
         " --set learner.checkpoint_every_steps=500";
}

fs::path OnlyRun(const fs::path& out) {
  std::vector<fs::path> runs;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(out, ec)) runs.push_back(entry.path());
  return runs.size() == 1 ? runs[0] : fs::path();
}

int Evaluate(const fs::path& dir, const fs::path& log, const std::string& extra = "") {
  return WaitExit(
      Launch(kBin.string() + "/cher-coordinator evaluate " + dir.string() + " " + extra, log), 120);
}

std::vector<std::string> Column(const fs::path& csv, const std::string& name) {
  const CsvTable table = CsvTable::Read(csv.string());
  std::vector<std::string> out;
  const auto at = table.Find(name);
  if (!at) return out;
  for (const auto& row : table.rows()) out.push_back(row[*at]);
  return out;
}

TEST(EvidenceTest, KeptPoliciesPlayTheCommonEpisodesAndStandAlone) {
  SKIP_WITHOUT_RUNTIME();
  TempDir dir;
  // two runs of other seeds and algorithms, side by side
  const pid_t a = Launch(SmallRun("cher", 3, 3000) + " --out " + (dir.path() / "a").string(),
                         dir.path() / "a.log");
  const pid_t b = Launch(SmallRun("hrl", 4, 3000) + " --out " + (dir.path() / "b").string(),
                         dir.path() / "b.log");
  ASSERT_EQ(WaitExit(a, 180), 0) << ReadFile(dir.path() / "a.log");
  ASSERT_EQ(WaitExit(b, 180), 0) << ReadFile(dir.path() / "b.log");
  const fs::path run_a = OnlyRun(dir.path() / "a"), run_b = OnlyRun(dir.path() / "b");
  for (const fs::path& run : {run_a, run_b}) {
    ASSERT_TRUE(fs::exists(run / rl::kPolicyFileName)) << run;
    EXPECT_LT(fs::file_size(run / rl::kPolicyFileName), 512u * 1024) << run;
    const rl::PolicyFile kept = rl::ReadPolicyFile((run / rl::kPolicyFileName).string());
    EXPECT_EQ(kept.run_id, run.filename().string());
    EXPECT_EQ(kept.steps, 3000);
  }

  // evaluate: 4 episodes per target, the same episodes for both, the same numbers twice
  for (const fs::path& run : {run_a, run_b}) {
    ASSERT_EQ(Evaluate(run, dir.path() / "evaluate.log", "--episodes 4"), 0)
        << ReadFile(dir.path() / "evaluate.log");
  }
  const fs::path final_a = run_a / "final_eval.csv", final_b = run_b / "final_eval.csv";
  ASSERT_EQ(CsvTable::Read(final_a.string()).rows().size(), 12u);  // 3 targets × 4
  EXPECT_EQ(Column(final_a, "target"),
            (std::vector<std::string>{"0", "0", "0", "0", "1", "1", "1", "1", "2", "2", "2", "2"}));
  EXPECT_EQ(Column(final_a, "episode_seed"), Column(final_b, "episode_seed"));
  EXPECT_EQ(Column(final_a, "episode_set"), std::vector<std::string>(12, "common-v1"));
  EXPECT_EQ(Column(final_a, "policy_steps"), std::vector<std::string>(12, "3000"));
  EXPECT_NE(Column(final_a, "return"), Column(final_b, "return"));  // two policies
  const std::string first = ReadFile(final_a);
  ASSERT_EQ(Evaluate(run_a, dir.path() / "again.log", "--episodes 4"), 0);
  EXPECT_EQ(ReadFile(final_a), first);

  // the policy alone films an episode
  fs::create_directories(dir.path() / "alone");
  fs::copy_file(run_a / rl::kPolicyFileName, dir.path() / "alone" / rl::kPolicyFileName);
  const fs::path still = dir.path() / "last.png";
  ASSERT_EQ(WaitExit(Launch(kBin.string() + "/cher-inspect video " +
                                (dir.path() / "alone" / rl::kPolicyFileName).string() + " --out " +
                                still.string() + " --max-steps 5",
                            dir.path() / "video.log"),
                     120),
            0)
      << ReadFile(dir.path() / "video.log");
  EXPECT_GT(fs::file_size(still), 0u);

  // and starts a run whose worker it is, frozen
  ASSERT_EQ(WaitExit(Launch(SmallRun("hrl", 5, 1500) + " --transfer-worker " +
                                (run_a / rl::kPolicyFileName).string() + " --out " +
                                (dir.path() / "t").string(),
                            dir.path() / "t.log"),
                     180),
            0)
      << ReadFile(dir.path() / "t.log");
  const rl::PolicyFile transferred =
      rl::ReadPolicyFile((OnlyRun(dir.path() / "t") / rl::kPolicyFileName).string());
  const rl::PolicyFile source = rl::ReadPolicyFile((run_a / rl::kPolicyFileName).string());
  ASSERT_EQ(transferred.acting.net_names.front(), "worker_actor");
  EXPECT_EQ(transferred.acting.net_params.front(), source.acting.net_params.front());
  EXPECT_EQ(transferred.worker, source.worker);

  // bad input: an unfinished run, a run keeping no policy, a sweep holding a foreign run; each
  // refused with a reason, exit 2, and no final_eval.csv written anywhere
  fs::remove(final_a);
  fs::remove(final_b);
  const fs::path unfinished = dir.path() / "unfinished", unkept = dir.path() / "unkept";
  fs::copy(run_a, unfinished, fs::copy_options::recursive);
  fs::remove(unfinished / "summary.json");
  fs::copy(run_a, unkept, fs::copy_options::recursive);
  fs::remove(unkept / rl::kPolicyFileName);
  const fs::path sweep = dir.path() / "sweep";
  fs::create_directories(sweep);
  fs::copy(run_a, sweep / run_a.filename(), fs::copy_options::recursive);
  fs::copy(run_b, sweep / run_b.filename(), fs::copy_options::recursive);
  WriteFile(sweep / "sweep.toml", "[sweep]\nname = \"one\"\n");
  WriteFile(sweep / "runs.json",
            json({{"point-maze/cher/s3", run_a.filename().string()}}).dump() + "\n");
  const std::vector<std::pair<fs::path, std::string>> refused = {
      {unfinished, "unfinished (no summary.json)"},
      {unkept, "keeps no policy"},
      {sweep, "is not one of this sweep's"}};
  for (const auto& [target, why] : refused) {
    const fs::path log = dir.path() / (target.filename().string() + ".log");
    EXPECT_EQ(Evaluate(target, log), 2) << ReadFile(log);
    EXPECT_NE(ReadFile(log).find(why), std::string::npos) << ReadFile(log);
  }
  for (const fs::path& run :
       {unfinished, unkept, sweep / run_a.filename(), sweep / run_b.filename()}) {
    EXPECT_FALSE(fs::exists(run / "final_eval.csv")) << run;
  }
}

double Steps(const fs::path& run) {
  return CsvTable::Read((run / "progress.csv").string()).Last("steps").value_or(0);
}

TEST(EvidenceTest, AThreeSegmentRunIsEvaluatedOnItsGridAndCountedOverEverySegment) {
  SKIP_WITHOUT_RUNTIME();
  TempDir dir;
  const fs::path out = dir.path() / "runs";
  using Clock = std::chrono::steady_clock;
  std::vector<double> lived_s;  // how long each coordinator ran, by this test's clock
  std::vector<double> walls_s;  // pids.json's wall_s after each
  fs::path run;
  auto segment = [&](const std::string& command, const std::string& name,
                     const std::function<bool()>& stop_when) {
    const Clock::time_point started = Clock::now();
    const pid_t pid = Launch(command, dir.path() / (name + ".log"));
    if (stop_when) {
      EXPECT_TRUE(WaitUntil(stop_when, 120)) << ReadFile(dir.path() / (name + ".log"));
      ::kill(pid, SIGINT);
    }
    const int code = WaitExit(pid, 180);
    lived_s.push_back(std::chrono::duration<double>(Clock::now() - started).count());
    // the run's wall time as this session left it in pids.json: every session's so far
    const std::string pids = run.empty() ? "" : ReadFile(run / "pids.json");
    walls_s.push_back(pids.empty() ? 0.0 : json::parse(pids).value("wall_s", 0.0));
    return code;
  };
  // segment 1: stopped by SIGINT once past step 2 500
  EXPECT_EQ(segment(SmallRun("cher", 0, 9000) + " --out " + out.string(), "one",
                    [&] {
                      run = OnlyRun(out);
                      return !run.empty() && Steps(run) >= 2500;
                    }),
            1);
  ASSERT_FALSE(run.empty());
  // segment 2: its eval actor killed once the evaluation at 4 500 is in, then SIGINT past 6 500
  bool eval_killed = false;
  EXPECT_EQ(segment(kBin.string() + "/cher-coordinator train --resume " + run.string(), "two",
                    [&] {
                      if (!eval_killed) {
                        const std::vector<double> evals =
                            CsvTable::Read((run / "eval.csv").string()).Numbers("steps");
                        const pid_t eval = RunningPid(run, "eval");
                        if (!evals.empty() && evals.back() >= 4500 && eval > 0) {
                          eval_killed = ::kill(eval, SIGKILL) == 0;
                        }
                        return false;
                      }
                      return Steps(run) >= 6500;
                    }),
            1);
  ASSERT_TRUE(eval_killed);
  // segment 3: to the end
  ASSERT_EQ(
      segment(kBin.string() + "/cher-coordinator train --resume " + run.string(), "three", nullptr),
      0)
      << ReadFile(dir.path() / "three.log");

  // eval.csv is exactly the grid, each step once
  EXPECT_EQ(CsvTable::Read((run / "eval.csv").string()).Numbers("steps"),
            (std::vector<double>{1500, 3000, 4500, 6000, 7500, 9000}));
  // every evaluation played its step's block of episodes (3 targets × 2 a block), whichever eval
  // actor played it
  const auto blocks =
      cher::testing::EvaluatedStepsAndFirstDraws(ReadFile(run / "logs" / "eval.log"));
  ASSERT_GE(blocks.size(), 6u);
  std::set<int64_t> first_draws;
  for (const auto& [step, first] : blocks) {
    EXPECT_EQ(first, (step / 1500 - 1) * 6) << "step " << step;
    first_draws.insert(first);
  }
  EXPECT_EQ(first_draws.size(), 6u);

  // the counts are the run's, over its three segments
  const json summary = json::parse(ReadFile(run / "summary.json"));
  EXPECT_EQ(summary["segments"], 3);
  EXPECT_EQ(summary["transport"]["learner_segments"], 3);
  const CsvTable transport = CsvTable::Read((run / "transport.csv").string());
  double chunks = 0;
  for (double c : transport.Numbers("chunks")) chunks += c;
  EXPECT_EQ(summary["transport"]["chunks"].get<double>(), chunks);
  EXPECT_GE(chunks, 9000 / 50);  // every step of the run came in a chunk of 50 once at least
  EXPECT_GE(summary["restarts"]["eval"].get<int>(), 1);
  // wall time over the three: each session adds its own clock to the earlier sessions', so what
  // it adds is more than nothing and less than it lived (its start and end lie outside that clock:
  // 0.2 s on a quiet machine, over half a second of a one-second session at a load of 10 on 2
  // CPUs, so no fixed share of its life can be asked of it). A session that counted only itself
  // would leave pids.json at its own time, and the third session (2 500 steps) lives less than
  // the first two (6 500), so it would add less than nothing
  ASSERT_EQ(walls_s.size(), 3u);
  double before = 0;
  for (size_t k = 0; k < 3; ++k) {
    const double added = walls_s[k] - before;
    EXPECT_LE(added, lived_s[k]) << "segment " << k + 1;
    EXPECT_GT(added, 0.0) << "segment " << k + 1 << ": " << walls_s[k] << " after " << before;
    before = walls_s[k];
  }
  EXPECT_NEAR(summary["wall_s"].get<double>(), walls_s[2], 0.5);
  // and progress.csv's learner wall time goes on across them
  const std::vector<double> wall =
      CsvTable::Read((run / "progress.csv").string()).Numbers("wall_s");
  for (size_t i = 1; i < wall.size(); ++i) EXPECT_GE(wall[i], wall[i - 1]) << "row " << i;
}

}  // namespace
}  // namespace cher::coordinator
