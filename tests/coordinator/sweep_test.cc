// Tests coordinator/sweep.cc and sweep_run.cc: expansion, bookkeeping, δ from references,
// results.csv, and a whole sweep over the fake runtime (fake_runtime.cc) with real processes.
#include "coordinator/sweep.h"

#include <gtest/gtest.h>
#include <signal.h>

#include <filesystem>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "common/util/check.h"
#include "common/util/csv.h"
#include "coordinator/run_files.h"
#include "tests/coordinator/test_support.h"

namespace cher::coordinator {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::PointSpec;
using testing::ReadFile;
using testing::TempDir;
using testing::WriteFile;

const char* const kLambdaSweep = R"(
[sweep]
envs = ["point-maze", "ant-maze"]
algos = ["hrl", "cher"]
seeds = [0, 1]
lambdas = [0.001, 0.01, 0.1]
[base.run]
steps = 1000
)";

TEST(SweepTest, ExpandsTheProductWithValuesForCherOnly) {
  const SweepSpec spec = ParseSweep(kLambdaSweep, "lambda.toml");
  const std::vector<SweepPoint> dut = ExpandSweep(spec);
  // per env: hrl × 2 seeds + cher × 3 λ × 2 seeds
  ASSERT_EQ(dut.size(), 2u * (2 + 6));
  // seed-major: every configuration of seed 0, then of seed 1
  EXPECT_EQ(dut[0].key, "point-maze/hrl/s0");
  EXPECT_EQ(dut[1].key, "point-maze/cher/s0/lambda=0.001");
  EXPECT_EQ(*dut[3].lambda, 0.1);
  EXPECT_EQ(dut[4].key, "point-maze/hrl/s1");
  EXPECT_EQ(*dut[7].lambda, 0.1);
  EXPECT_EQ(dut[8].env, "ant-maze");
  for (const SweepPoint& p : dut) {
    EXPECT_EQ(p.lambda.has_value(), p.algo == "cher") << p.key;
    EXPECT_FALSE(p.reference);
  }
}

TEST(SweepTest, CooperationSweepRunsItsReferencesFirst) {
  const SweepSpec spec = ParseSweep(R"(
[sweep]
envs = ["ant-gather"]
algos = ["hrl", "cher"]
seeds = [0, 1]
coop_ratios = [0.0, 0.5, 0.75]
)",
                                    "coop.toml");
  const std::vector<SweepPoint> dut = ExpandSweep(spec);
  // the hrl grid points are the references themselves: 2 + 3 × 2
  ASSERT_EQ(dut.size(), 8u);
  EXPECT_TRUE(dut[0].reference && dut[1].reference);
  EXPECT_EQ(dut[0].key, "ant-gather/hrl/s0");
  EXPECT_EQ(dut[2].key, "ant-gather/cher/s0/rho=0");
  EXPECT_FALSE(dut[2].reference);
}

TEST(SweepTest, BadSweepFilesAreNamed) {
  auto rejected = [](const std::string& text, const std::string& part) {
    try {
      ParseSweep(text, "s.toml");
      ADD_FAILURE() << "accepted " << text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("s.toml"), std::string::npos) << e.what();
    }
  };
  const std::string head = "[sweep]\nenvs=[\"point-maze\"]\nalgos=[\"cher\"]\nseeds=[0]\n";
  rejected(head + "lambdas=[0.1]\ndeltas=[-1.0]\n", "not 2");
  rejected(head + "seed=[1]\n", "sweep.seed");
  rejected(head + "[base.algo]\nlamda=1.0\n", "algo.lamda");
  rejected("[sweep]\nenvs=[\"point-maze\"]\nalgos=[\"hrl\"]\nseeds=[0]\nlambdas=[0.1]\n", "cher");
}

TEST(SweepTest, BookkeepingSkipsFinishedAndResumesUnfinished) {
  TempDir dir;
  const SweepSpec spec = ParseSweep(kLambdaSweep, "lambda.toml");
  const std::vector<SweepPoint> points = ExpandSweep(spec);
  PrepareSweepDir(dir.str(), kLambdaSweep, spec);
  const std::map<std::string, std::string> ids = AssignRunIds(dir.str(), points);
  ASSERT_EQ(ids.size(), points.size());
  EXPECT_EQ(AssignRunIds(dir.str(), points), ids);  // bindings are stable

  const fs::path finished = dir.path() / ids.at(points[0].key);
  const fs::path unfinished = dir.path() / ids.at(points[1].key);
  fs::create_directories(finished);
  WriteFile(finished / "config.toml", "");
  WriteFile(finished / "summary.json", "{}");
  fs::create_directories(unfinished);
  WriteFile(unfinished / "config.toml", "");
  EXPECT_EQ(ActionFor(dir.str(), ids.at(points[0].key)), PointAction::kSkip);
  EXPECT_EQ(ActionFor(dir.str(), ids.at(points[1].key)), PointAction::kResume);
  EXPECT_EQ(ActionFor(dir.str(), ids.at(points[2].key)), PointAction::kStart);
}

TEST(SweepTest, RefusesToMixSweeps) {
  TempDir dir;
  const SweepSpec spec = ParseSweep(kLambdaSweep, "a.toml");
  PrepareSweepDir(dir.str(), kLambdaSweep, spec);
  PrepareSweepDir(dir.str(), kLambdaSweep, spec);  // the same sweep again is fine
  const std::string other = std::string(kLambdaSweep) + "\n[base.eval]\nepisodes = 2\n";
  EXPECT_THROW(PrepareSweepDir(dir.str(), other, ParseSweep(other, "b.toml")), Error);

  TempDir runs;
  fs::create_directories(runs.path() / "some-run");
  WriteFile(runs.path() / "some-run" / "config.toml", "");
  EXPECT_THROW(PrepareSweepDir(runs.str(), kLambdaSweep, spec), Error);
}

TEST(SweepTest, CooperationPointTakesDeltaFromItsReferences) {
  TempDir dir;
  const std::string text = R"(
[sweep]
envs = ["ant-gather"]
algos = ["cher"]
seeds = [0, 1]
coop_ratios = [0.5]
[base.run]
steps = 1000
)";
  const SweepSpec spec = ParseSweep(text, "coop.toml");
  const std::vector<SweepPoint> points = ExpandSweep(spec);
  ASSERT_EQ(points.size(), 4u);  // 2 references + 2 cher
  const std::map<std::string, std::string> ids = AssignRunIds(dir.str(), points);
  std::string reference;
  // not finished yet: no J
  EXPECT_FALSE(SweepReferenceJ(dir.str(), spec, points, ids, "ant-gather", &reference));
  const double late_q[2] = {-8.0, -12.0};
  for (int i = 0; i < 2; ++i) {
    const fs::path run = dir.path() / ids.at(points[i].key);
    fs::create_directories(run);
    WriteFile(run / "summary.json", "{}");
    // only the rows in the last 10 % of steps count
    WriteFile(run / "progress.csv", "steps,q_worker\n100,-99\n500,-50\n950," +
                                        std::to_string(late_q[i]) + "\n1000," +
                                        std::to_string(late_q[i]) + "\n");
  }
  const std::optional<double> j =
      SweepReferenceJ(dir.str(), spec, points, ids, "ant-gather", &reference);
  ASSERT_TRUE(j.has_value());
  EXPECT_NEAR(*j, -10.0, 1e-9);
  const std::string text_of_point = PointConfigText(spec, points[2], j, reference);
  const config::RunConfig c = config::ParseRunConfig(text_of_point, "point");
  EXPECT_NEAR(*c.algo.delta, -5.0, 1e-9);  // δ = (1 − 0.5)·(−10)
  EXPECT_NEAR(*c.cooperation.coop_ratio, 0.5, 1e-12);
  EXPECT_NEAR(*c.cooperation.reference_j, -10.0, 1e-9);
  EXPECT_EQ(c.cooperation.reference, reference);
  EXPECT_EQ(c.run.steps, 1000);
}

class SweepRunTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::MakeFakeBin(dir_.path() / "bin");
    ::setenv("CHER_CONFIGS_DIR", CHER_SOURCE_DIR "/configs", 1);
    ::setenv("CHER_FAKE_ROWS", "5", 1);
    ::setenv("CHER_FAKE_ROW_MS", "20", 1);
    options_.out = (dir_.path() / "sweep").string();
    options_.max_parallel = 2;
    options_.train.bin_dir = (dir_.path() / "bin").string();
    options_.train.port_lock_dir = (dir_.path() / "ports").string();
    options_.train.stop_grace_s = 2;
    sweep_file_ = dir_.path() / "smoke.toml";
    WriteFile(sweep_file_,
              "[sweep]\nenvs = [\"point-maze\"]\nalgos = [\"hrl\", \"cher\"]\n"
              "seeds = [0, 1]\n[base.run]\nsteps = 500\nactors = 1\n"
              "lcm_url = \"udpm://239.255.76.67:" +
                  std::to_string(testing::TestBasePort()) +
                  "?ttl=0\"\n"
                  "[base.eval]\nevery_steps = 100\n");
  }

  int Run() {
    std::ostringstream out;
    std::ostringstream err;
    const int code = RunSweep(sweep_file_.string(), options_, PointSpec, out, err);
    err_ = err.str();
    out_ = out.str();
    return code;
  }

  TempDir dir_;
  SweepOptions options_;
  fs::path sweep_file_;
  std::string out_;
  std::string err_;
};

TEST_F(SweepRunTest, RunsEveryPointWritesResultsAndSkipsThemNextTime) {
  ASSERT_EQ(Run(), 0) << err_;
  const fs::path sweep = options_.out;
  const CsvTable results = CsvTable::Read((sweep / "results.csv").string());
  ASSERT_EQ(results.rows().size(), 4u) << ReadFile(sweep / "results.csv");
  std::string header;
  for (const std::string& h : results.header()) header += (header.empty() ? "" : ",") + h;
  EXPECT_EQ(header, kResultsHeader);
  EXPECT_EQ(results.Numbers("steps"), (std::vector<double>(4, 500.0)));
  EXPECT_EQ(results.Numbers("eval_success"), (std::vector<double>(4, 1.0)));
  EXPECT_EQ(results.rows()[0][2], "hrl");
  EXPECT_EQ(results.Numbers("lambda")[0], 0.0);
  EXPECT_EQ(results.rows()[1][2], "cher");  // seed-major: both algorithms of seed 0 first
  EXPECT_EQ(results.rows()[2][2], "hrl");
  EXPECT_TRUE(fs::exists(sweep / "report" / "README.md"));
  EXPECT_TRUE(fs::exists(sweep / "report" / "point-maze_eval_success.png"));
  // each run had its own port
  std::set<std::string> urls;
  for (const std::string& run : FindRunDirs(sweep.string())) {
    urls.insert(config::LoadRunConfig(run + "/config.toml").run.lcm_url);
  }
  EXPECT_EQ(urls.size(), 1u + (options_.max_parallel > 1));  // two at once: two ports in use
  // each run evaluated on the common episodes as it finished, and the report says so
  for (const std::string& run : FindRunDirs(sweep.string())) {
    EXPECT_EQ(CsvTable::Read(run + "/final_eval.csv").rows().size(), 300u) << run;  // 3 × 100
  }
  EXPECT_NE(ReadFile(sweep / "report" / "README.md").find("common-v1, 100 per target"),
            std::string::npos);
  // a run finished without it (an older sweep) gets it at the next sweep's merge
  const std::string first = FindRunDirs(sweep.string()).front();
  fs::remove(first + "/final_eval.csv");

  // run again: every point is finished and skipped, nothing restarts
  ASSERT_EQ(Run(), 0) << err_;
  EXPECT_NE(err_.find("0 to run"), std::string::npos) << err_;
  for (const std::string& run : FindRunDirs(sweep.string())) {
    EXPECT_EQ(testing::CountLines(run + "/starts.learner"), 1) << run;
  }
  EXPECT_TRUE(fs::exists(first + "/final_eval.csv"));
}

TEST_F(SweepRunTest, ResumesAnUnfinishedRun) {
  ASSERT_EQ(Run(), 0) << err_;
  const std::vector<std::string> runs = FindRunDirs(options_.out);
  ASSERT_EQ(runs.size(), 4u);
  // make one run unfinished again, as if its coordinator had died after a checkpoint
  fs::remove(fs::path(runs[1]) / "summary.json");
  ASSERT_EQ(Run(), 0) << err_;
  EXPECT_NE(err_.find("resuming"), std::string::npos) << err_;
  EXPECT_EQ(ReadFile(fs::path(runs[1]) / "starts.learner"), "fresh\nresume\n");
  EXPECT_EQ(ReadFile(fs::path(runs[0]) / "starts.learner"), "fresh\n");
  EXPECT_TRUE(fs::exists(fs::path(runs[1]) / "summary.json"));
}

TEST_F(SweepRunTest, AnInterruptStopsItsRunsPolitelyAndTheNextSweepResumesThem) {
  ::setenv("CHER_FAKE_ROWS", "40", 1);
  ::setenv("CHER_FAKE_ROW_MS", "100", 1);
  auto supervised = [&] {  // runs whose train has reached its supervision loop
    std::vector<fs::path> runs;
    if (!fs::exists(options_.out)) return runs;
    for (const auto& entry : fs::directory_iterator(options_.out)) {
      if (fs::exists(entry.path() / "pids.json")) runs.push_back(entry.path());
    }
    return runs;
  };
  int code = -1;
  std::thread sweep([&] { code = Run(); });
  const bool both_running = testing::WaitUntil([&] { return supervised().size() == 2; }, 30.0);
  ASSERT_EQ(::kill(::getpid(), SIGINT), 0);
  sweep.join();
  ASSERT_TRUE(both_running) << err_;
  EXPECT_EQ(code, 1);
  EXPECT_NE(err_.find("sweep interrupted; run it again to resume"), std::string::npos) << err_;
  // each run was told to stop, and stopped as an interrupted train does: unfinished, resumable
  for (const fs::path& run : supervised()) {
    EXPECT_FALSE(fs::exists(run / "summary.json")) << run;
    EXPECT_EQ(json::parse(ReadFile(run / "pids.json")).value("stop_reason", ""), "interrupted")
        << run;
  }
  ::setenv("CHER_FAKE_ROWS", "5", 1);
  ::setenv("CHER_FAKE_ROW_MS", "20", 1);
  ASSERT_EQ(Run(), 0) << err_;
  EXPECT_NE(err_.find("resuming"), std::string::npos) << err_;
  EXPECT_EQ(CsvTable::Read((fs::path(options_.out) / "results.csv").string()).rows().size(), 4u);
}

TEST_F(SweepRunTest, ASecondSweepOnOneDirectoryIsRefusedAndTheFirstFinishes) {
  ::setenv("CHER_FAKE_ROWS", "20", 1);
  ::setenv("CHER_FAKE_ROW_MS", "50", 1);
  int first = -1;
  std::string first_err;
  std::thread sweep([&] {
    std::ostringstream out, err;
    first = RunSweep(sweep_file_.string(), options_, PointSpec, out, err);
    first_err = err.str();
  });
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        return fs::exists(fs::path(options_.out) / "sweep.lock") &&
               !FindRunDirs(options_.out).empty();
      },
      30.0));
  // the second would have taken the first's running points for failed ones
  EXPECT_EQ(Run(), 2);
  EXPECT_NE(err_.find("sweep.lock is held by pid " + std::to_string(::getpid())), std::string::npos)
      << err_;
  EXPECT_NE(err_.find("cher-coordinator sweep"), std::string::npos) << err_;
  sweep.join();
  EXPECT_EQ(first, 0) << first_err;
  EXPECT_EQ(first_err.find("failed"), std::string::npos) << first_err;
  EXPECT_EQ(CsvTable::Read((fs::path(options_.out) / "results.csv").string()).rows().size(), 4u);
}

TEST_F(SweepRunTest, APointIndexOutsideTheSweepIsRefusedAndNothingRuns) {
  // a Slurm array off by one gave --point -5, which ran every point of the sweep
  for (const int bad : {-5, -1, 4}) {
    SCOPED_TRACE(bad);
    options_.only_point = bad;
    EXPECT_EQ(Run(), 2) << err_;
    EXPECT_NE(err_.find("--point " + std::to_string(bad) + " is out of range"), std::string::npos)
        << err_;
    EXPECT_NE(err_.find("the sweep has 4 points, 0 to 3"), std::string::npos) << err_;
    EXPECT_FALSE(fs::exists(options_.out)) << "a refused --point still prepared the sweep";
  }
}

TEST_F(SweepRunTest, ThePlanResolvesEveryPointAsItsRunWouldAndNamesOneThatWouldBeRefused) {
  options_.plan_only = true;
  ASSERT_EQ(Run(), 0) << err_;
  EXPECT_NE(out_.find("points 4\n"), std::string::npos) << out_;
  EXPECT_TRUE(fs::is_empty(fs::path(options_.out) / "points"));  // the scratch file is gone
  struct Refused {
    std::string sweep;
    std::vector<std::string> parts;
  };
  const std::string head = "[sweep]\nseeds = [0]\n";
  const Refused cases[] = {
      // no configs/moon-maze-hrl.toml: the run would refuse it
      {head + "envs = [\"point-maze\", \"moon-maze\"]\nalgos = [\"hrl\", \"cher\"]\n",
       {"sweep point 2 (moon-maze/hrl/s0) would be refused", "no shipped configuration"}},
      {head + "envs = [\"point-maze\"]\nalgos = [\"cher\", \"sac\"]\n",
       {"'sweep.algos'", "unknown algorithm", "sac"}},
      {head + "envs = [\"point-maze\"]\nalgos = [\"cher\"]\nlambdas = [0.01, nan]\n",
       {"'sweep.lambdas' must hold finite numbers", "nan"}},
      {head + "envs = [\"point-maze\"]\nalgos = [\"cher\"]\nlambdas = [inf]\n",
       {"'sweep.lambdas' must hold finite numbers", "inf"}},
      // valid as a layer, too large once resolved against the environment
      {head + "envs = [\"point-maze\"]\nalgos = [\"hrl\"]\n"
              "[base.algo]\nbuffer_transitions = 10000000000\n",
       {"sweep point 0 (point-maze/hrl/s0) would be refused", "'algo.buffer_transitions'", "GiB"}},
  };
  for (const Refused& c : cases) {
    SCOPED_TRACE(c.sweep);
    fs::remove_all(options_.out);
    WriteFile(sweep_file_, c.sweep);
    EXPECT_EQ(Run(), 2) << err_;
    for (const std::string& part : c.parts) {
      EXPECT_NE(err_.find(part), std::string::npos) << err_;
    }
    EXPECT_EQ(out_.find("points "), std::string::npos) << "a refused plan was listed: " << out_;
  }
}

}  // namespace
}  // namespace cher::coordinator
