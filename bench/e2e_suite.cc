// cher-bench e2e: whole runs of real processes over LCM. For point-maze and ant-maze, CHER runs of
// `cher-coordinator train` (learner, 1, 2 or 4 actors, and the eval actor: the run's evaluation
// budget is part of the figure) beside the same work done in one process by
// support::InProcessDriver on the run's own resolved config, and beside the learner alone: the
// run's journal replayed (the same chunks, the same updates, checked record by record, no actors).
// Those runs use one learner thread; ring, point-maze and ant-maze with 2 actors then run at 2
// learner threads beside the same run at 1: steps/s once learning runs (from a quarter of the
// budget to its end: a run of 200 000 steps is that, where the 6 000 here spend a sixth of their
// time starting processes and taking the 1 000 steps before learning starts, which no thread
// count changes) and over the whole run, chunk loss, and what a step cost the actors while they
// acted. Every 2-thread figure depends on what moving a cache line between the cores costs, which
// on some VMs changes by 4x from hour to hour: the suite measures it before and after those runs.
// Last, where the CPU runs bf16, the same three 2-actor runs at one learner thread with the
// learner's networks at bf16 ([nn] precision = "bf16") beside the same run at fp32 right before
// it: the same figures but the actors' (whose single-sample inference is float at either).
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "bench/bench_runs.h"
#include "bench/suites.h"
#include "common/config/run_config.h"
#include "common/envs/registry.h"
#include "common/nn/precision.h"
#include "common/util/thread_pool.h"
#include "learner/journal_replay.h"
#include "support/inprocess_driver.h"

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
// the 2-thread rows' window starts here, a quarter of the budget: past learning_starts and the
// updates owed for it, so both runs are learning throughout
constexpr double kLearningFraction = 0.25;

// The same run's work in one process: its resolved config, one acting loop, evaluations at the
// same steps (those below the budget; the run's final evaluation is outside its timing too).
RunRates InProcess(const fs::path& run_dir) {
  const config::RunConfig config = config::LoadRunConfig((run_dir / "config.toml").string());
  const auto train_env = envs::MakeEnvironment(config.run.env, config.env);
  const auto eval_env = envs::MakeEnvironment(config.run.env, config.env);
  rl::LearnerCore learner(config.algo, config::TaskOf(config));
  support::DriverConfig driver;
  driver.total_steps = config.run.steps - 1;
  driver.chunk_steps = config.actor.chunk_steps;
  driver.eval_every = config.eval.enabled ? config.eval.every_steps : 0;
  driver.eval_episodes = config.eval.episodes;
  driver.seed = config.run.seed;
  driver.exploration = config.exploration;
  const support::DriverResult result =
      support::InProcessDriver(train_env.get(), eval_env.get(), &learner, driver).Run();
  return {result.steps / result.wall_s, result.updates / result.wall_s};
}

// The learner alone: the run's journal through LearnerCore, timed over the learner's own work.
double LearnerAloneStepsPerS(const fs::path& run_dir, const fs::path& scratch) {
  const learner::ReplayResult replay =
      learner::ReplayJournal((run_dir / "journal.lcm").string(), scratch.string(), std::nullopt);
  return replay.steps / replay.learn_s;
}

double ChunkLossPct(const fs::path& run) {
  const ChunkCounts chunks = ChunkCountsOf(run);
  return 100.0 * chunks.lost / static_cast<double>(chunks.received + chunks.lost);
}

std::vector<std::string> Sets(int learner_threads) {
  std::string threads = "learner.threads=";
  threads += std::to_string(learner_threads);  // not `"…" + to_string`: GCC 12's false -Wrestrict
  return {std::string(kRandomSteps), std::string(kLearningStarts), threads};
}

// The runs at 1, 2 and 4 actors, one learner thread: each against the same run in one process
// and against its learner alone
void AddActorRows(int64_t steps, const ScratchDir& scratch, std::vector<BenchRow>* rows) {
  for (const std::string env : {"point-maze", "ant-maze"}) {
    std::optional<RunRates> in_process;
    for (int actors : {1, 2, 4}) {
      const std::string name = "e2e_" + env + "_" + std::to_string(actors) + "actors";
      std::fprintf(stderr, "cher-bench e2e: %s, %lld steps\n", name.c_str(),
                   static_cast<long long>(steps));
      const fs::path run = Train(scratch.path() / name, env, actors, steps, Sets(1));
      const RunRates rates = WholeRunRates(run, steps);
      if (!in_process) {
        std::fprintf(stderr, "cher-bench e2e: %s in one process\n", env.c_str());
        in_process = InProcess(run);
      }
      std::fprintf(stderr, "cher-bench e2e: %s, the learner alone (journal replay)\n",
                   name.c_str());
      const double alone = LearnerAloneStepsPerS(run, scratch.path() / (name + "-replay"));
      rows->push_back(
          {name + "_steps_per_s", rates.steps_per_s, in_process->steps_per_s, Unit::kPerS});
      rows->push_back(
          {name + "_updates_per_s", rates.updates_per_s, in_process->updates_per_s, Unit::kPerS});
      rows->push_back(
          {name + "_vs_learner_alone_steps_per_s", rates.steps_per_s, alone, Unit::kPerS});
      rows->push_back({name + "_chunk_loss_pct", ChunkLossPct(run), std::nullopt, Unit::kPct});
    }
  }
}

// The learner's nn products on 2 threads against 1 (learner.threads), 2 actors each
void AddThreadsRows(int64_t steps, const ScratchDir& scratch, std::vector<BenchRow>* rows) {
  if (AvailableCpus() < 2) {
    std::fprintf(stderr,
                 "cher-bench e2e: 1 CPU in this process's affinity mask; the 2-thread "
                 "rows are left out\n");
    return;
  }
  AddParamsRewriteRows("e2e_before_threads_", rows);
  for (const std::string env : {"ring", "point-maze", "ant-maze"}) {
    const std::string name = "e2e_" + env + "_2actors";
    // the 1-thread run right before its 2-thread one, not the one above minutes earlier: the
    // machine's state drifts (the rewrite rows)
    std::fprintf(stderr, "cher-bench e2e: %s, 1 learner thread\n", name.c_str());
    const fs::path one = Train(scratch.path() / (name + "_1threads"), env, 2, steps, Sets(1));
    std::fprintf(stderr, "cher-bench e2e: %s, 2 learner threads\n", name.c_str());
    const fs::path run = Train(scratch.path() / (name + "_2threads"), env, 2, steps, Sets(2));
    rows->push_back({name + "_2threads_steps_per_s",
                     WindowRates(run, steps, kLearningFraction).steps_per_s,
                     WindowRates(one, steps, kLearningFraction).steps_per_s, Unit::kPerS});
    rows->push_back({name + "_2threads_whole_run_steps_per_s",
                     WholeRunRates(run, steps).steps_per_s, WholeRunRates(one, steps).steps_per_s,
                     Unit::kPerS});
    rows->push_back(
        {name + "_2threads_chunk_loss_pct", ChunkLossPct(run), std::nullopt, Unit::kPct});
    // the actors beside a learner on 2 threads against beside one on 1, which leaves them the
    // second core: a pool that spun on the actors' CPU would raise the first
    rows->push_back({name + "_2threads_actor_us_per_step", ActingUsPerStep(run),
                     ActingUsPerStep(one), Unit::kUs});
  }
  AddParamsRewriteRows("e2e_after_threads_", rows);
}

// The learner's networks at bf16 against fp32 ([nn] precision), 2 actors, 1 learner thread
void AddPrecisionRows(int64_t steps, const ScratchDir& scratch, std::vector<BenchRow>* rows) {
  if (!nn::Bf16Available()) {
    std::fprintf(stderr, "cher-bench e2e: no bf16 products here; the _bf16 rows are left out\n");
    return;
  }
  for (const std::string env : {"ring", "point-maze", "ant-maze"}) {
    const std::string name = "e2e_" + env + "_2actors";
    // the fp32 run right before its bf16 one, as the 1-thread run before its 2-thread one
    std::fprintf(stderr, "cher-bench e2e: %s, fp32 networks\n", name.c_str());
    const fs::path fp32 = Train(scratch.path() / (name + "_fp32"), env, 2, steps, Sets(1));
    std::fprintf(stderr, "cher-bench e2e: %s, bf16 networks\n", name.c_str());
    std::vector<std::string> sets = Sets(1);
    sets.emplace_back("nn.precision=\"bf16\"");
    const fs::path run = Train(scratch.path() / (name + "_bf16"), env, 2, steps, sets);
    rows->push_back({name + "_bf16_steps_per_s",
                     WindowRates(run, steps, kLearningFraction).steps_per_s,
                     WindowRates(fp32, steps, kLearningFraction).steps_per_s, Unit::kPerS});
    rows->push_back({name + "_bf16_whole_run_steps_per_s", WholeRunRates(run, steps).steps_per_s,
                     WholeRunRates(fp32, steps).steps_per_s, Unit::kPerS});
    rows->push_back({name + "_bf16_chunk_loss_pct", ChunkLossPct(run), std::nullopt, Unit::kPct});
  }
}

}  // namespace

std::vector<BenchRow> RunE2eSuite(const BenchOptions& options) {
  const int64_t steps = options.run_steps > 0 ? options.run_steps : kDefaultRunSteps;
  ScratchDir scratch;
  std::vector<BenchRow> rows;
  using Part = BenchOptions::E2ePart;
  const auto runs = [&](Part part) {
    return options.e2e_part == Part::kAll || options.e2e_part == part;
  };
  if (runs(Part::kActors)) AddActorRows(steps, scratch, &rows);
  if (runs(Part::kThreads)) AddThreadsRows(steps, scratch, &rows);
  if (runs(Part::kPrecision)) AddPrecisionRows(steps, scratch, &rows);
  return rows;
}

}  // namespace cher::bench
