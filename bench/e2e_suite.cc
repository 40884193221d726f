// cher-bench e2e: whole runs of real processes over LCM. For point-maze and ant-maze, CHER runs of
// `cher-coordinator train` (learner, 1, 2 or 4 actors, and the eval actor: the run's evaluation
// budget is part of the figure) beside the same work done in one process by rl::InProcessDriver
// on the run's own resolved config, and beside the learner alone: the run's journal replayed
// (the same chunks, the same updates, checked record by record, no actors).
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "bench/bench_runs.h"
#include "bench/suites.h"
#include "common/config/run_config.h"
#include "common/envs/registry.h"
#include "common/rl/inprocess_driver.h"
#include "learner/replay.h"

namespace cher::bench {
namespace {

namespace fs = std::filesystem;

constexpr int64_t kDefaultRunSteps = 6000;  // 5000 of them learning, after learning_starts
// acting starts from the policy well inside the run (the shipped ant configs act randomly for
// their first 10 000 steps, which would leave policy inference out of the figure)
constexpr char kRandomSteps[] = "exploration.random_steps=2000";
// learning from step 1 000, as when these rows were first measured (the shipped default now
// follows the authors: no updates during the random steps)
constexpr char kLearningStarts[] = "algo.learning_starts=1000";

// The same run's work in one process: its resolved config, one acting loop, evaluations at the
// same steps (those below the budget; the run's final evaluation is outside its timing too).
RunRates InProcess(const fs::path& run_dir) {
  const config::RunConfig config = config::LoadRunConfig((run_dir / "config.toml").string());
  const auto train_env = envs::MakeEnvironment(config.run.env, config.env);
  const auto eval_env = envs::MakeEnvironment(config.run.env, config.env);
  rl::LearnerCore learner(config.algo, config::TaskOf(config));
  rl::DriverConfig driver;
  driver.total_steps = config.run.steps - 1;
  driver.chunk_steps = config.actor.chunk_steps;
  driver.eval_every = config.eval.enabled ? config.eval.every_steps : 0;
  driver.eval_episodes = config.eval.episodes;
  driver.seed = config.run.seed;
  driver.exploration = config.exploration;
  const rl::DriverResult result =
      rl::InProcessDriver(train_env.get(), eval_env.get(), &learner, driver).Run();
  return {result.steps / result.wall_s, result.updates / result.wall_s};
}

// The learner alone: the run's journal through LearnerCore, timed over the learner's own work.
double LearnerAloneStepsPerS(const fs::path& run_dir, const fs::path& scratch) {
  const learner::ReplayResult replay =
      learner::ReplayJournal((run_dir / "journal.lcm").string(), scratch.string(), std::nullopt);
  return replay.steps / replay.learn_s;
}

}  // namespace

std::vector<BenchRow> RunE2eSuite(const BenchOptions& options) {
  const int64_t steps = options.run_steps > 0 ? options.run_steps : kDefaultRunSteps;
  ScratchDir scratch;
  std::vector<BenchRow> rows;
  for (const std::string env : {"point-maze", "ant-maze"}) {
    std::optional<RunRates> in_process;
    for (int actors : {1, 2, 4}) {
      const std::string name = "e2e_" + env + "_" + std::to_string(actors) + "actors";
      std::fprintf(stderr, "cher-bench e2e: %s, %lld steps\n", name.c_str(),
                   static_cast<long long>(steps));
      const fs::path run = Train(scratch.path() / name, env, actors, steps,
                                 {std::string(kRandomSteps), std::string(kLearningStarts)});
      const RunRates rates = WholeRunRates(run, steps);
      if (!in_process) {
        std::fprintf(stderr, "cher-bench e2e: %s in one process\n", env.c_str());
        in_process = InProcess(run);
      }
      std::fprintf(stderr, "cher-bench e2e: %s, the learner alone (journal replay)\n",
                   name.c_str());
      const double alone = LearnerAloneStepsPerS(run, scratch.path() / (name + "-replay"));
      rows.push_back(
          {name + "_steps_per_s", rates.steps_per_s, in_process->steps_per_s, Unit::kPerS});
      rows.push_back(
          {name + "_updates_per_s", rates.updates_per_s, in_process->updates_per_s, Unit::kPerS});
      rows.push_back(
          {name + "_vs_learner_alone_steps_per_s", rates.steps_per_s, alone, Unit::kPerS});
      const ChunkCounts chunks = ChunkCountsOf(run);
      rows.push_back({name + "_chunk_loss_pct",
                      100.0 * chunks.lost / static_cast<double>(chunks.received + chunks.lost),
                      std::nullopt, Unit::kPct});
    }
  }

  return rows;
}

}  // namespace cher::bench
