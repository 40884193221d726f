// Tests coordinator/report.cc: plots from CSV files written here, statistics over seeds, and
// runs that diverged or cannot be read.
#include "coordinator/report.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "common/util/check.h"
#include "common/util/csv.h"
#include "coordinator/run_files.h"
#include "tests/coordinator/test_support.h"

namespace cher::coordinator {
namespace {

namespace fs = std::filesystem;
using testing::ReadFile;
using testing::TempDir;
using testing::WriteFile;
using testing::WriteFinalEval;
using testing::WriteRun;

bool IsPng(const fs::path& path) {
  const std::string bytes = ReadFile(path);
  return bytes.size() > 1000 && bytes.substr(1, 3) == "PNG";
}

TEST(ReportTest, MeanAndStdOverRunsAtCommonSteps) {
  const std::vector<std::vector<std::pair<double, double>>> series = {
      {{250, 1.0}, {502, 3.0}}, {{249, 3.0}, {500, 5.0}, {751, 7.0}}};
  const auto dut = MeanStdOverRuns(series, 250.0);
  ASSERT_EQ(dut.size(), 3u);
  EXPECT_EQ(dut[0][0], 250.0);
  EXPECT_DOUBLE_EQ(dut[0][1], 2.0);
  EXPECT_NEAR(dut[0][2], std::sqrt(2.0), 1e-12);  // sample std of {1, 3}
  EXPECT_EQ(dut[0][3], 2.0);
  EXPECT_DOUBLE_EQ(dut[1][1], 4.0);
  EXPECT_EQ(dut[2][3], 1.0);
  EXPECT_EQ(dut[2][2], 0.0);
}

TEST(ReportTest, RunReportDrawsPngsFromItsCsvs) {
  TempDir dir;
  const fs::path run = dir.path() / "point-maze-cher-s0-aaaaaa";
  WriteRun(run, "cher", 0, -3.0);
  const std::string readme = WriteReport(run.string());
  EXPECT_EQ(readme, (run / "report" / "README.md").string());
  for (const char* png : {"eval_success", "eval_return", "train_return", "lambda", "q_worker"}) {
    EXPECT_TRUE(IsPng(run / "report" / (std::string(png) + ".png"))) << png;
  }
  const std::string md = ReadFile(readme);
  EXPECT_NE(md.find("point-maze-cher-s0-aaaaaa"), std::string::npos);
  EXPECT_NE(md.find("![point-maze evaluation success rate](eval_success.png)"), std::string::npos);
}

TEST(ReportTest, SweepReportAveragesSeedsPerConfiguration) {
  TempDir dir;
  WriteRun(dir.path() / "point-maze-hrl-s0-aaaaaa", "hrl", 0, 0);
  WriteRun(dir.path() / "point-maze-hrl-s1-bbbbbb", "hrl", 1, 0);
  WriteRun(dir.path() / "point-maze-cher-s0-cccccc", "cher", 0, -3.0);
  WriteRun(dir.path() / "point-maze-cher-s1-dddddd", "cher", 1, -3.0);
  // the hrl runs finished (a summary.json marks it), the cher runs did not
  for (const char* run : {"point-maze-hrl-s0-aaaaaa", "point-maze-hrl-s1-bbbbbb"}) {
    WriteFile(dir.path() / run / "summary.json", "{\"wall_s\": 60}");
  }
  const std::string readme = WriteReport(dir.str());
  EXPECT_TRUE(IsPng(dir.path() / "report" / "point-maze_eval_success.png"));
  EXPECT_TRUE(IsPng(dir.path() / "report" / "point-maze_q_worker.png"));
  // the hrl group's success at step 250: seeds give 0.2 and 0.3 → 0.25 ± 0.0707
  const std::string data =
      ReadFile(dir.path() / "report" / "data" / "point-maze_hrl.success_rate.dat");
  EXPECT_NE(data.find("250 0.25 0.0707107 2"), std::string::npos) << data;
  const std::string md = ReadFile(readme);
  // final performance: last evaluations 0.8 and 0.9, each seed's value shown; at 2 seeds the
  // interval is their range, and it says so
  EXPECT_NE(md.find("| point-maze hrl | eval success | each run's own, at its final step "
                    "(eval.csv) | 2 | s0 0.800, s1 0.900 | 0.850 | 0.850 | [0.800, 0.900] | "
                    "range (n = 2) | 0 | 1000–1001 | 1m00s |"),
            std::string::npos)
      << md;
  EXPECT_EQ(md.find("95 % interval"), std::string::npos) << md;
  // unfinished runs are labelled partial, never passed off as final
  EXPECT_NE(md.find("| point-maze cher δ=-3.000 (partial: 2 of 2 runs unfinished) | eval success"),
            std::string::npos)
      << md;
  // the band is the minimum to the maximum over seeds
  EXPECT_NE(data.find("250 0.25 0.0707107 2 0.2 0.3"), std::string::npos) << data;
  EXPECT_NE(md.find("point-maze cher δ=-3.000"), std::string::npos) << md;
}

// a run whose λ column is `lambdas` at steps 250, 500, 750, 1000
void WriteLambdas(const fs::path& run, const std::vector<double>& lambdas) {
  std::string progress = "steps,return_mean100,lambda,q_worker\n";
  for (size_t i = 0; i < lambdas.size(); ++i) {
    progress += std::to_string(250 * (i + 1)) + ",-5," + std::to_string(lambdas[i]) + ",-3\n";
  }
  WriteFile(run / "progress.csv", progress);
}

TEST(ReportTest, LambdaIsDrawnOnALogAxisWhereItSpansDecadesWithoutTheRunsThatHaveNone) {
  TempDir dir;
  WriteRun(dir.path() / "point-maze-hrl-s0-aaaaaa", "hrl", 0, 0);
  WriteLambdas(dir.path() / "point-maze-hrl-s0-aaaaaa", {0, 0, 0, 0});
  WriteRun(dir.path() / "point-maze-cher-s0-bbbbbb", "cher", 0, -3.0);
  WriteLambdas(dir.path() / "point-maze-cher-s0-bbbbbb", {1e-4, 2e-3, 3.0, 0.5});
  WriteReport(dir.str());
  const std::string gp = ReadFile(dir.path() / "report" / "point-maze_lambda.gp");
  EXPECT_NE(gp.find("set logscale y"), std::string::npos) << gp;
  EXPECT_NE(gp.find("cher"), std::string::npos) << gp;
  EXPECT_EQ(gp.find("hrl"), std::string::npos) << "HRL has no λ: " << gp;
  EXPECT_TRUE(IsPng(dir.path() / "report" / "point-maze_lambda.png"));

  // a λ within one decade keeps the linear axis; no λ at all draws no λ figure
  WriteLambdas(dir.path() / "point-maze-cher-s0-bbbbbb", {0.01, 0.01, 0.02, 0.01});
  WriteReport(dir.str());
  EXPECT_EQ(ReadFile(dir.path() / "report" / "point-maze_lambda.gp").find("logscale"),
            std::string::npos);
  TempDir hrl_only;
  WriteRun(hrl_only.path() / "point-maze-hrl-s0-aaaaaa", "hrl", 0, 0);
  WriteLambdas(hrl_only.path() / "point-maze-hrl-s0-aaaaaa", {0, 0, 0, 0});
  const std::string md = ReadFile(WriteReport(hrl_only.str()));
  EXPECT_FALSE(fs::exists(hrl_only.path() / "report" / "point-maze_lambda.png"));
  EXPECT_EQ(md.find("λ over time"), std::string::npos) << md;
}

TEST(ReportTest, WhatAStepCostTheLearnerIsTabledForTheFinishedRunsThatMeasuredIt) {
  TempDir dir;
  // HRL s0: 50 CPU s over 1 000 steps in 60 s of wall; HIRO s0 and s1: 80 and 100 CPU s on one
  // learner thread and s3 130 on two, a row of its own; an unfinished HIRO s2 and a finished
  // HRL s1 from before the column are left out
  const auto run = [&dir](const std::string& name, const std::string& algo, int seed,
                          const std::string& cpu, bool finished, int threads) {
    const fs::path path = dir.path() / name;
    WriteRun(path, algo, seed, 0, "[learner]\nthreads = " + std::to_string(threads) + "\n");
    WriteFile(path / "progress.csv", "steps,return_mean100,lambda,q_worker" +
                                         std::string(cpu.empty() ? "" : ",learner_cpu_s") +
                                         "\n500,-5,0,-3" + (cpu.empty() ? "" : ",1") +
                                         "\n1000,-5,0,-3" + (cpu.empty() ? "" : "," + cpu) + "\n");
    if (finished) WriteFile(path / "summary.json", "{\"wall_s\": 60}");
  };
  run("point-maze-hrl-s0-aaaaaa", "hrl", 0, "50", true, 1);
  run("point-maze-hrl-s1-bbbbbb", "hrl", 1, "", true, 1);
  run("point-maze-hiro-s0-cccccc", "hiro", 0, "80", true, 1);
  run("point-maze-hiro-s1-dddddd", "hiro", 1, "100", true, 1);
  run("point-maze-hiro-s2-eeeeee", "hiro", 2, "120", false, 1);
  run("point-maze-hiro-s3-ffffff", "hiro", 3, "130", true, 2);
  const std::string md = ReadFile(WriteReport(dir.str()));
  EXPECT_NE(md.find("## What a step cost the learner"), std::string::npos) << md;
  EXPECT_NE(md.find("| point-maze hrl | 1 | 1 | s0 50.000 | 50.000 | 60.000 |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("| point-maze hiro | 1 | 2 | s0 80.000, s1 100.000 | 90.000 | 60.000 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| point-maze hiro | 2 | 1 | s3 130.000 | 130.000 | 60.000 |"),
            std::string::npos)
      << md;
  // no run that measured it: no table
  TempDir before;
  WriteRun(before.path() / "point-maze-hrl-s0-aaaaaa", "hrl", 0, 0);
  WriteFile(before.path() / "point-maze-hrl-s0-aaaaaa" / "summary.json", "{\"wall_s\": 60}");
  EXPECT_EQ(ReadFile(WriteReport(before.str())).find("What a step cost"), std::string::npos);
}

TEST(ReportTest, EvaluationsAreDrawnOverTheLearnersWallClockTimeToo) {
  TempDir dir;
  const fs::path fast = dir.path() / "point-maze-cher-s0-aaaaaa";
  const fs::path slow = dir.path() / "point-maze-hiro-s0-bbbbbb";
  WriteRun(fast, "cher", 0, 0);
  WriteRun(slow, "hiro", 0, 0);
  // the learner logged 100 s per 250 steps (cher) and 300 s (hiro): the evaluations at 250·i
  // steps lie at 100·i and 300·i s; hiro's at 500 steps, between two rows, is interpolated
  WriteFile(fast / "progress.csv",
            "steps,return_mean100,lambda,q_worker,wall_s\n250,-5,0.01,-3,100\n500,-5,0.01,-3,200\n"
            "750,-5,0.01,-3,300\n1000,-5,0.01,-3,400\n");
  WriteFile(slow / "progress.csv",
            "steps,return_mean100,lambda,q_worker,wall_s\n250,-5,0,-3,300\n750,-5,0,-3,900\n"
            "1000,-5,0,-3,1200\n");
  const std::string md = ReadFile(WriteReport(dir.str()));
  EXPECT_NE(md.find("evaluation success rate over wall-clock time"), std::string::npos) << md;
  EXPECT_TRUE(IsPng(dir.path() / "report" / "point-maze_eval_success_wall.png"));
  EXPECT_TRUE(IsPng(dir.path() / "report" / "point-maze_eval_return_wall.png"));
  // the data files: (seconds, mean, ...) rows binned at a 50th of the longest run (1 200 s)
  auto data_of = [&dir](const std::string& algo) {
    for (const auto& entry : fs::directory_iterator(dir.path() / "report" / "data")) {
      const std::string name = entry.path().filename().string();
      if (name.find("_" + algo) != std::string::npos && name.ends_with(".success_rate.wall.dat")) {
        return ReadFile(entry.path());
      }
    }
    ADD_FAILURE() << "no wall-clock data of " << algo;
    return std::string();
  };
  const std::string cher = data_of("cher");
  EXPECT_NE(cher.find("\n96 0.2 "), std::string::npos) << cher;   // 100 s, in the 96 s bin
  EXPECT_NE(cher.find("\n408 0.8 "), std::string::npos) << cher;  // 400 s
  const std::string hiro = data_of("hiro");
  EXPECT_NE(hiro.find("\n600 0.4 "), std::string::npos) << hiro;   // 500 steps: 600 s
  EXPECT_NE(hiro.find("\n1200 0.8 "), std::string::npos) << hiro;  // 1 000 steps: 1 200 s
  EXPECT_NE(ReadFile(dir.path() / "report" / "point-maze_eval_success_wall.gp")
                .find("wall-clock time of the learner (s)"),
            std::string::npos);
}

TEST(ReportTest, DivergedAndUnreadableRunsAreNamedNotAveraged) {
  TempDir dir;
  WriteRun(dir.path() / "point-maze-hrl-s0-aaaaaa", "hrl", 0, 0);
  WriteRun(dir.path() / "point-maze-hrl-s1-bbbbbb", "hrl", 1, 0);
  // seed 2 diverged: its critic loss became NaN
  const fs::path bad = dir.path() / "point-maze-hrl-s2-cccccc";
  WriteRun(bad, "hrl", 2, 0);
  WriteFile(bad / "progress.csv",
            "steps,return_mean100,critic_loss_worker\n250,-9,0.5\n500,-8,nan\n");
  // seed 3's config was cut mid-write
  const fs::path torn = dir.path() / "point-maze-hrl-s3-dddddd";
  WriteRun(torn, "hrl", 3, 0);
  WriteFile(torn / "config.toml", "[run]\nenv = \"point-ma");
  // the report of the others is written, and the run left out makes it an error
  try {
    WriteReport(dir.str());
    ADD_FAILURE() << "a run that could not be read was no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("1 of 4 runs could not be read"), std::string::npos)
        << e.what();
  }
  const std::string md = ReadFile(dir.path() / "report" / "README.md");
  // only seeds 0 and 1 are averaged: the same row as without the bad runs, one left out
  EXPECT_NE(md.find("| point-maze hrl (partial: 2 of 2 runs unfinished) | eval success | each "
                    "run's own, at its final step (eval.csv) | 2 | s0 0.800, s1 0.900 | 0.850 | "
                    "0.850 | [0.800, 0.900] | range (n = 2) | 1 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("point-maze-hrl-s2-cccccc (point-maze hrl): critic_loss_worker is nan at "
                    "step 500"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("Runs that could not be read"), std::string::npos) << md;
  EXPECT_NE(md.find("point-maze-hrl-s3-dddddd"), std::string::npos) << md;
}

TEST(ReportTest, SettingsOutsideThePapersGridsAreSaidInTheReport) {
  TempDir dir;
  const fs::path run = dir.path() / "point-maze-cher-s0-eeeeee";
  WriteRun(run, "cher", 0, 0);
  WriteFile(run / "config.toml",
            "[run]\nenv = \"point-maze\"\nalgo = \"cher\"\nsteps = 1000\nrun_id = \"" +
                run.filename().string() + "\"\n[algo]\nlambda = 0.1\n");
  const std::string md = ReadFile(WriteReport(run.string()));
  EXPECT_NE(md.find("Outside the paper's settings"), std::string::npos) << md;
  EXPECT_NE(md.find("fixed λ = 0.1 is outside the paper's grid [0.005, 0.01]"), std::string::npos)
      << md;
}

// the cells of the final-performance row of `configuration` and `measure` (configuration,
// measure, episodes, n, per seed, mean, IQM, interval, method, diverged, steps, wall); empty when
// the table has none
std::vector<std::string> FinalRow(const std::string& md, const std::string& configuration,
                                  const std::string& measure) {
  const std::string start = "\n| " + configuration + " | " + measure + " | ";
  const size_t at = md.find(start);
  if (at == std::string::npos) return {};
  const std::string line = md.substr(at + 3, md.find('\n', at + 1) - at - 3);
  std::vector<std::string> cells;
  size_t from = 0;
  for (size_t bar; (bar = line.find(" | ", from)) != std::string::npos; from = bar + 3) {
    cells.push_back(line.substr(from, bar - from));
  }
  cells.push_back(line.substr(from, line.rfind(" |") - from));
  return cells;
}

// `report` on a copy of results/<sweep> (its committed report removed): the README's text, after
// checking that each of `pngs` was drawn
std::string RedrawCommitted(const TempDir& dir, const std::string& sweep,
                            const std::vector<std::string>& pngs) {
  const fs::path copy = dir.path() / sweep;
  fs::copy(std::string(CHER_SOURCE_DIR "/results/") + sweep, copy, fs::copy_options::recursive);
  fs::remove_all(copy / "report");
  const std::string md = ReadFile(WriteReport(copy.string()));
  for (const std::string& png : pngs) {
    EXPECT_TRUE(IsPng(copy / "report" / (png + ".png"))) << sweep << ": " << png;
  }
  return md;
}

TEST(ReportTest, TheCommittedCampaignResultsAreRedrawn) {
  // results/ holds each campaign sweep's small files; `report` must redraw them as committed
  TempDir dir;
  const std::string md = RedrawCommitted(dir, "paper-ring",
                                         {"ring_eval_return", "ring_eval_episode_speed_mean_mps",
                                          "ring_eval_episode_speed_std_mps", "ring_train_return"});
  EXPECT_EQ(md.find("evaluation success"), std::string::npos) << "the ring defines no success";
  EXPECT_NE(md.find("## Final performance over seeds"), std::string::npos) << md;
  // row 1 complete: three seeds of each, the figures of docs/RESULTS.md
  const auto hrl = FinalRow(md, "ring hrl", "eval return");
  ASSERT_EQ(hrl.size(), 12u) << md;
  EXPECT_EQ(hrl[3], "3");
  EXPECT_EQ(hrl[4], "s0 1934.973, s1 1303.219, s2 1312.842");
  EXPECT_EQ(hrl[5], "1517.011");
  EXPECT_EQ(hrl[8], "range (n = 3)");
  EXPECT_EQ(FinalRow(md, "ring cher λ=0.0100", "eval return").at(5), "1355.188") << md;
  EXPECT_EQ(FinalRow(md, "ring td3", "return_mean100").at(5), "461.228") << md;
  // TD3 against HRL on the ring: the comparison's row (exact permutation p of 3 against 3)
  EXPECT_NE(md.find("| ring hrl | ring td3 | return_mean100 | 3 / 3 | 1204.394 | 0.010 | 0.100 "
                    "(exact permutation (all 20 splits)) | 1.00 [1.00, 1.00] |"),
            std::string::npos)
      << md;
}

TEST(ReportTest, TheCommittedDynamicLambdaRowIsRedrawnWithItsSpaceTimeDiagram) {
  // campaign row 4: CHER with dynamic λ on the ring, its traces (cher-actor --trace) committed
  TempDir dir;
  const std::string md =
      RedrawCommitted(dir, "paper-ring-dynamic",
                      {"ring_lambda", "ring_q_worker", "ring_space_time", "ring_eval_return"});
  EXPECT_NE(md.find("ring_space_time.png"), std::string::npos) << md;
  // the dynamic λ runs from 1e-5 to about 7: a log axis
  EXPECT_NE(md.find("λ over time (log axis)"), std::string::npos) << md;
  EXPECT_EQ(FinalRow(md, "ring cher ρ=0.250", "return_mean100").at(5), "1256.271") << md;
}

TEST(ReportTest, TheCommittedAntGatherRowIsRedrawnWithItsGoalTrajectories) {
  // campaign row 2 with the sampler that draws every step (4 of 6 runs), traces committed
  TempDir dir;
  const std::string md = RedrawCommitted(dir, "paper-ant-gather-period-end",
                                         {"ant-gather_goal_trajectories", "ant-gather_eval_return",
                                          "ant-gather_eval_fell", "ant-gather_q_worker"});
  EXPECT_EQ(md.find("evaluation success"), std::string::npos) << "Gather defines no success";
  // three of the four worker critics left their bound 0 (q_worker > 0): listed, left out
  const auto hrl = FinalRow(md, "ant-gather hrl", "return_mean100");
  ASSERT_EQ(hrl.size(), 12u) << md;
  EXPECT_EQ(hrl[3], "1");
  EXPECT_EQ(hrl[5], "1.090");
  EXPECT_EQ(hrl[9], "1");
  EXPECT_TRUE(FinalRow(md, "ant-gather cher λ=0.0100", "return_mean100").empty()) << md;
  for (const char* run :
       {"ant-gather-cher-s0-ed1f05", "ant-gather-cher-s1-430346", "ant-gather-hrl-s1-1ff125"}) {
    EXPECT_NE(md.find(std::string("* ") + run), std::string::npos) << run << "\n" << md;
  }
  // every CHER seed diverged: the figure still shows the lowest, and says it diverged
  const std::string gp = ReadFile(dir.path() / "paper-ant-gather-period-end" / "report" /
                                  "ant-gather_goal_trajectories.gp");
  EXPECT_NE(gp.find("ant-gather cher λ=0.0100 s0, diverged"), std::string::npos) << gp;
}

TEST(ReportTest, TheCommittedAntGatherRowWithTheAuthorsSamplerIsRedrawn) {
  // campaign row 2 again with h-baselines' worker sampler (seeds 0, 1 and 2), traces committed
  TempDir dir;
  const std::string md = RedrawCommitted(dir, "paper-ant-gather",
                                         {"ant-gather_goal_trajectories", "ant-gather_q_worker"});
  EXPECT_EQ(FinalRow(md, "ant-gather hrl", "return_mean100").at(5), "1.430") << md;
  // CHER s0's worker critic left its bound (q_worker 234 at step 597 950): out of the mean
  const auto cher = FinalRow(md, "ant-gather cher λ=0.0100", "return_mean100");
  ASSERT_EQ(cher.size(), 12u) << md;
  EXPECT_EQ(cher[3], "2");
  EXPECT_EQ(cher[5], "2.510");
  EXPECT_EQ(cher[9], "1");
  EXPECT_NE(md.find("* ant-gather-cher-s0-c81529 (ant-gather cher λ=0.0100): q_worker is 234.2 at "
                    "step 597950"),
            std::string::npos)
      << md;
  // the goal-trajectory figure shows the trained policy the tables speak of: CHER's lowest seed
  // that did not diverge (s1), HRL's s0
  const std::string gp =
      ReadFile(dir.path() / "paper-ant-gather" / "report" / "ant-gather_goal_trajectories.gp");
  EXPECT_NE(gp.find("ant-gather cher λ=0.0100 s1"), std::string::npos) << gp;
  EXPECT_EQ(gp.find("ant-gather cher λ=0.0100 s0"), std::string::npos) << gp;
  EXPECT_NE(gp.find("ant-gather hrl s0"), std::string::npos) << gp;
}

TEST(ReportTest, TheCommittedAntGatherRowWithTheAuthorsGradientIsRedrawn) {
  // campaign row 3: CHER with cg_form = "code", 3 seeds, traces committed
  TempDir dir;
  const std::string md = RedrawCommitted(dir, "paper-ant-gather-code",
                                         {"ant-gather_goal_trajectories", "ant-gather_q_worker"});
  EXPECT_EQ(FinalRow(md, "ant-gather cher λ=0.0100", "return_mean100").at(5), "3.577") << md;
}

TEST(ReportTest, TheCommittedAntMazeRowIsRedrawnWithItsSuccessRates) {
  // campaign row 5, complete: three seeds of each at 1.5 M steps
  TempDir dir;
  const std::string md = RedrawCommitted(dir, "paper-ant-maze",
                                         {"ant-maze_goal_trajectories", "ant-maze_eval_success_t0",
                                          "ant-maze_eval_success_t2", "ant-maze_q_worker"});
  EXPECT_EQ(FinalRow(md, "ant-maze hrl", "eval success").at(5), "0.422") << md;
  const auto cher = FinalRow(md, "ant-maze cher λ=0.0050", "eval success");
  ASSERT_EQ(cher.size(), 12u) << md;
  EXPECT_EQ(cher[4], "s0 0.600, s1 0.500, s2 0.667");
  EXPECT_EQ(cher[5], "0.589");
  EXPECT_EQ(cher[7], "[0.500, 0.667]");
  EXPECT_EQ(cher[8], "range (n = 3)");
  // CHER against HRL: Welch's p, the exact permutation p and P(X > Y), and no "95 %" on a range
  EXPECT_NE(md.find("| ant-maze cher λ=0.0050 | ant-maze hrl | eval success | 3 / 3 | 0.167 | "
                    "0.165 | 0.200 (exact permutation (all 20 splits)) | 0.89 [0.56, 1.00] |"),
            std::string::npos)
      << md;
  EXPECT_EQ(md.find("95 % interval"), std::string::npos) << md;
  // the paper's three Ant Maze panels, one per evaluation target
  EXPECT_NE(md.find("evaluation success at target (0, 16)"), std::string::npos) << md;
  // the best evaluation at each target (HIRO's protocol): only CHER s2 ever reached (0, 16)
  EXPECT_NE(md.find("| ant-maze cher λ=0.0050 | (0, 16) | 3 | s0 0.000, s1 0.000, s2 0.300 "
                    "(1300000) | 0.100 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| ant-maze hrl | (16, 0) | 3 | s0 1.000 (800000), s1 1.000 (1100000), s2 "
                    "0.900 (1150000) | 0.967 |"),
            std::string::npos)
      << md;
}

TEST(ReportTest, TheCommittedVisualAntMazeRowIsRedrawnOverStepsAndWallClockTime) {
  // campaign row 6, partial: one seed each, 1 M of the paper's 2.5 M steps
  TempDir dir;
  const std::string md =
      RedrawCommitted(dir, "paper-visual-ant-maze",
                      {"visual-ant-maze_eval_success", "visual-ant-maze_eval_success_wall",
                       "visual-ant-maze_eval_return_wall"});
  EXPECT_NE(md.find("| visual-ant-maze-cher-s0-de72ae | visual-ant-maze | cher | 0 | 0.0050 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| 1000008 | 0.467 |"), std::string::npos) << md;  // CHER
  EXPECT_NE(md.find("| 1000008 | 0.633 |"), std::string::npos) << md;  // HIRO
}

TEST(ReportTest, TwoSweepsReportTogetherTheirPrecisionsApartOnTheEpisodesBothHave) {
  // fp32 runs evaluated only on their own episodes, bf16 runs on the common ones as well
  TempDir dir;
  const fs::path fp32 = dir.path() / "fp32", bf16 = dir.path() / "bf16";
  WriteRun(fp32 / "point-maze-hrl-s0-aaaaaa", "hrl", 0, 0);
  WriteRun(fp32 / "point-maze-hrl-s1-bbbbbb", "hrl", 1, 0);
  for (int seed : {0, 1}) {
    const fs::path run = bf16 / ("point-maze-hrl-s" + std::to_string(seed) + "-cccccc");
    WriteRun(run, "hrl", seed, 0, "[nn]\nprecision = \"bf16\"\n");
    WriteFinalEval(run, 0.5 + 0.2 * seed, -2.0);
  }
  const fs::path out = dir.path() / "side-by-side";
  const std::string readme = WriteReport({fp32.string(), bf16.string()}, out.string());
  EXPECT_EQ(readme, (out / "README.md").string());
  EXPECT_TRUE(IsPng(out / "point-maze_eval_success.png"));
  const std::string md = ReadFile(readme);
  EXPECT_NE(md.find("# cher report: fp32 + bf16\n"), std::string::npos) << md;
  const std::string bf16_label = "| point-maze hrl bf16 (partial: 2 of 2 runs unfinished) | ";
  EXPECT_NE(md.find(bf16_label + "final success | common-v1, 2 per target (final_eval.csv) | 2 | "
                                 "s0 0.500, s1 0.700 |"),
            std::string::npos)
      << md;
  // the fp32 runs have only their own final evaluations: the bf16 runs' own are shown too, and
  // the two configurations compared on those, never on episodes only one of them played
  EXPECT_NE(md.find(bf16_label + "eval success | each run's own, at its final step (eval.csv) | 2 "
                                 "| s0 0.800, s1 0.900 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| point-maze hrl | point-maze hrl bf16 | eval success | 2 / 2 | 0.000 |"),
            std::string::npos)
      << md;
  EXPECT_EQ(md.find("| point-maze hrl bf16 | final success"), std::string::npos) << md;

  // alone, the bf16 sweep has every run on the common episodes and shows only those
  WriteReport(bf16.string());
  const std::string alone = ReadFile(bf16 / "report" / "README.md");
  EXPECT_NE(alone.find(bf16_label + "final success"), std::string::npos) << alone;
  EXPECT_EQ(alone.find(bf16_label + "eval success"), std::string::npos) << alone;

  // several directories need --out; a run given twice is refused, naming it
  EXPECT_THROW(WriteReport({fp32.string(), bf16.string()}, ""), Error);
  try {
    WriteReport({fp32.string(), (fp32 / "point-maze-hrl-s0-aaaaaa").string()}, out.string());
    FAIL() << "a run given twice";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("point-maze-hrl-s0-aaaaaa is in"), std::string::npos)
        << e.what();
  }
}

TEST(ReportTest, TheCommittedHighwayRunsAreRedrawnBesideTheAllHumanHighway) {
  // campaign row 8 as far as it has run: its runs' final evaluations, and the same 20 episodes
  // driven all human (results/paper-highway/all-human-highway-common-v1.csv)
  TempDir dir;
  const std::string md = RedrawCommitted(
      dir, "paper-highway", {"highway_space_time", "highway_eval_episode_speed_mean_mps"});
  for (const char* row : {"| highway | final return | common-v1, 20 episodes "
                          "(all-human-highway-common-v1.csv) | 20 | 7216.163 |",
                          "| highway | final episode_speed_mean_mps | common-v1, 20 episodes "
                          "(all-human-highway-common-v1.csv) | 20 | 6.972 |",
                          "| highway | final episode_speed_std_mps | common-v1, 20 episodes "
                          "(all-human-highway-common-v1.csv) | 20 | 4.942 |"}) {
    EXPECT_NE(md.find(row), std::string::npos) << row << "\n" << md;
  }
  EXPECT_NE(md.find("## All-human driving on the same episodes"), std::string::npos) << md;
}

TEST(ReportTest, TheCommittedBf16RunsAreRedrawnBesideRow3sFp32Runs) {
  // issue 40 item 4: row 3's configuration at bf16 beside row 3 (results/paper-ant-gather-code),
  // as results/paper-ant-gather-code-bf16/report-vs-fp32 was drawn
  TempDir dir;
  std::vector<std::string> sweeps;
  for (const char* sweep : {"paper-ant-gather-code", "paper-ant-gather-code-bf16"}) {
    const fs::path copy = dir.path() / sweep;
    fs::copy(std::string(CHER_SOURCE_DIR "/results/") + sweep, copy, fs::copy_options::recursive);
    sweeps.push_back(copy.string());
  }
  const std::string md = ReadFile(WriteReport(sweeps, (dir.path() / "side-by-side").string()));
  // two of the three bf16 worker critics left their bound 0, none of row 3's
  for (const char* run : {"* ant-gather-cher-s0-629ef9 (ant-gather cher λ=0.0100 bf16): q_worker "
                          "is 98.3 at step 591700",
                          "* ant-gather-cher-s2-57bab6 (ant-gather cher λ=0.0100 bf16): q_worker "
                          "is 135.0 at step 978850"}) {
    EXPECT_NE(md.find(run), std::string::npos) << run << "\n" << md;
  }
  EXPECT_EQ(FinalRow(md, "ant-gather cher λ=0.0100", "return_mean100").at(4),
            "s0 4.150, s1 2.840, s2 3.740")
      << md;
  const auto bf16 = FinalRow(md, "ant-gather cher λ=0.0100 bf16", "return_mean100");
  ASSERT_EQ(bf16.size(), 12u) << md;
  EXPECT_EQ(bf16[4], "s1 2.750");
  EXPECT_EQ(bf16[9], "2");  // diverged, left out
  // compared on the episodes both played: each run's own final evaluation
  EXPECT_NE(md.find("| ant-gather cher λ=0.0100 | ant-gather cher λ=0.0100 bf16 | eval return | "
                    "3 / 1 | 1.600 |"),
            std::string::npos)
      << md;
}

TEST(ReportTest, AnAllHumanReferenceOfOtherEpisodesIsRefusedNamingIt) {
  TempDir dir;
  for (int seed : {0, 1}) {
    const fs::path run = dir.path() / ("point-maze-hrl-s" + std::to_string(seed) + "-aaaaaa");
    WriteRun(run, "hrl", seed, 0);
    WriteFinalEval(run, 0.5, -2.0);  // two episodes of common-v1
  }
  const fs::path reference = dir.path() / "all-human-point-maze-common-v1.csv";
  WriteFile(reference,
            "episode,target,episode_seed,episode_set,policy_steps,success,return\n"
            "0,0,100,common-v1,1000,1,-1.5\n1,0,101,common-v1,1000,0,-2.5\n");
  EXPECT_NE(ReadFile(WriteReport(dir.str()))
                .find("| point-maze | final return | common-v1, 2 per target "
                      "(all-human-point-maze-common-v1.csv) | 2 | -2.000 |"),
            std::string::npos);
  // one episode short of the runs' final evaluation
  WriteFile(reference,
            "episode,target,episode_seed,episode_set,policy_steps,success,return\n"
            "0,0,100,common-v1,1000,1,-1.5\n");
  try {
    WriteReport(dir.str());
    FAIL() << "a reference of 1 episode against the runs' 2";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("all-human-point-maze-common-v1.csv: 1 episode(s) of "
                                         "target 0 where the runs' final evaluation has 2"),
              std::string::npos)
        << e.what();
  }
}

TEST(ReportTest, EmptyDirectoryIsAnError) {
  TempDir dir;
  EXPECT_THROW(WriteReport(dir.str()), Error);
}

}  // namespace
}  // namespace cher::coordinator
