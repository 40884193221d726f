// Every shipped config and sweep against the paper's cooperation settings (appendix D): the fixed
// λ of each task and the cooperation ratio ρ of the dynamic λ ("δ at 25 % of the HRL worker
// return" on Ant Gather is ρ = 0.75, "75 %" elsewhere ρ = 0.25). The table is written here from
// the paper, not read from the code it checks.
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "common/config/run_config.h"
#include "coordinator/run_setup.h"
#include "coordinator/sweep.h"
#include "tests/coordinator/test_support.h"

namespace cher::coordinator {
namespace {

namespace fs = std::filesystem;

struct PaperCooperation {
  double lambda;
  double coop_ratio;
};

// paper appendix D; point-maze is not a paper task: it takes the navigation tasks' values; the
// appendix's Visual Ant Maze names none: it takes Ant Maze's
const std::map<std::string, PaperCooperation> kPaper = {
    {"ant-gather", {0.01, 0.75}},      {"ant-maze", {0.005, 0.25}},
    {"ant-four-rooms", {0.005, 0.25}}, {"ring", {0.01, 0.25}},
    {"highway", {0.01, 0.25}},         {"point-maze", {0.005, 0.25}},
    {"visual-ant-maze", {0.005, 0.25}}};

// sweeps that vary λ or ρ on purpose: the paper's own δ study on Ant Gather (§5.5), whose ratios
// include its figures' 91.7 % and the no-cooperation 0
const std::set<std::string> kStudies = {"ant-gather-coop.toml"};

// the authors' HIRO call, hbaselines/goal_conditioned/base.py:587 at 5c5522b: `k=8` candidate
// goals (the paper's table says 10)
constexpr int kAuthorsHiroCandidates = 8;

TEST(PaperSettingsTest, EveryTaskDefaultIsThePapers) {
  for (const auto& [env, paper] : kPaper) {
    const envs::EnvSpec spec = RegistrySpec(env, {});
    EXPECT_EQ(spec.default_lambda, paper.lambda) << env;
    EXPECT_EQ(spec.default_coop_ratio, paper.coop_ratio) << env;
  }
}

TEST(PaperSettingsTest, EveryShippedConfigResolvesToThePapersLambda) {
  const std::string configs = CHER_SOURCE_DIR "/configs";
  int checked = 0;
  for (const auto& entry : fs::directory_iterator(configs)) {
    if (entry.path().extension() != ".toml") continue;
    const config::RunConfig shipped = config::LoadRunConfig(entry.path().string());
    TrainRequest request;
    request.env = shipped.run.env;
    request.algo = shipped.run.algo;
    const config::RunConfig c = ResolveTrainConfig(request, configs, RegistrySpec);
    ASSERT_TRUE(kPaper.contains(c.run.env)) << entry.path();
    if (c.algo.algo == rl::Algo::kCher && !c.algo.delta) {
      EXPECT_EQ(c.algo.lambda, kPaper.at(c.run.env).lambda) << entry.path();
    }
    EXPECT_TRUE(config::PaperRangeNotes(c).empty()) << entry.path();
    // the authors' code: no updates during the random steps, the worker bootstraps at a fall and
    // never draws a period's last step
    EXPECT_EQ(c.algo.learning_starts, c.exploration.random_steps) << entry.path();
    EXPECT_TRUE(c.algo.worker_bootstraps_at_termination) << entry.path();
    EXPECT_FALSE(c.algo.worker_samples_period_end) << entry.path();
    EXPECT_EQ(c.algo.hiro_candidates, kAuthorsHiroCandidates) << entry.path();
    ++checked;
  }
  // 6 environments × 5 algorithms, and visual-ant-maze × the two built for its frames
  EXPECT_EQ(checked, 32);
}

TEST(PaperSettingsTest, EveryShippedSweepUsesThePapersLambdaAndRatio) {
  int cooperation_points = 0;
  for (const auto& entry : fs::directory_iterator(CHER_SOURCE_DIR "/configs/sweeps")) {
    if (entry.path().extension() != ".toml") continue;
    const std::string name = entry.path().filename().string();
    const SweepSpec spec = LoadSweep(entry.path().string());
    for (const SweepPoint& p : ExpandSweep(spec)) {
      ASSERT_TRUE(kPaper.contains(p.env)) << name;
      const PaperCooperation& paper = kPaper.at(p.env);
      if (kStudies.contains(name)) continue;
      if (p.lambda) {
        EXPECT_EQ(*p.lambda, paper.lambda) << name << " " << p.key;
        ++cooperation_points;
      }
      if (p.coop_ratio) {
        EXPECT_EQ(*p.coop_ratio, paper.coop_ratio) << name << " " << p.key;
        ++cooperation_points;
      }
      EXPECT_FALSE(p.delta) << name << ": a fixed δ is not the paper's protocol";
    }
  }
  EXPECT_GE(cooperation_points, 6) << "the dynamic-λ comparison sweeps";
}

TEST(PaperSettingsTest, SettingsOutsideThePapersGridsAreNamed) {
  config::RunConfig c;
  c.run.env = "ring";
  c.algo.algo = rl::Algo::kCher;
  c.task.default_lambda = 0.01;
  c.task.default_coop_ratio = 0.25;
  c.algo.lambda = 0.01;
  EXPECT_TRUE(config::PaperRangeNotes(c).empty());
  c.algo.lambda = 0.1;
  ASSERT_EQ(config::PaperRangeNotes(c).size(), 1u);
  EXPECT_NE(config::PaperRangeNotes(c)[0].find("λ = 0.1 is outside the paper's grid"),
            std::string::npos)
      << config::PaperRangeNotes(c)[0];
  c.algo.delta = -100.0;
  c.cooperation.coop_ratio = 0.9;
  ASSERT_EQ(config::PaperRangeNotes(c).size(), 1u);
  EXPECT_NE(config::PaperRangeNotes(c)[0].find("ρ = 0.9 is outside"), std::string::npos);
  c.cooperation.coop_ratio = 0.5;
  EXPECT_TRUE(config::PaperRangeNotes(c).empty());
  c.algo.algo = rl::Algo::kHrl;  // λ = 0 by definition
  c.algo.delta.reset();
  c.algo.lambda = 0.0;
  EXPECT_TRUE(config::PaperRangeNotes(c).empty());
}

}  // namespace
}  // namespace cher::coordinator
