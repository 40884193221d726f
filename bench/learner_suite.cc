// cher-bench learner: one worker TD3 update and one manager CHER update at batch 128 with the Ant
// shapes, at 1 and 2 nn threads (or the counts --learner-threads names), beside the same math in
// PyTorch at the same number of intra-op threads (bench/torch_learner.py); where the CPU runs bf16,
// both again with the networks' passes at bf16 (…_b128_bf16_<N>threads, the peer under
// torch.autocast to bfloat16). HIRO's relabelling of one manager batch (hiro_relabel_b128). With 2
// CPUs, also what sharing a network's parameters between two cores costs on this machine
// (shared_params_rewrite_*, local_params_rewrite_*).
#include <atomic>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "bench/ant_learner.h"
#include "bench/suites.h"
#include "bench/timing.h"
#include "common/nn/precision.h"
#include "common/nn/threads.h"
#include "common/rl/hiro.h"
#include "common/rl/learner_core.h"
#include "common/util/check.h"
#include "common/util/thread_pool.h"

namespace cher::bench {

rl::TaskSpec AntTask() {
  rl::TaskSpec task;
  task.shape = {/*obs_dim=*/30, /*context_dim=*/2, /*goal_dim=*/15, /*action_dim=*/8};
  task.action_low.assign(8, -30.f);
  task.action_high.assign(8, 30.f);
  std::vector<int> indices(15);
  for (int i = 0; i < 15; ++i) indices[i] = i;
  const std::vector<float> high = {10, 10, 0.5, 1, 1, 1, 1, 0.5, 0.3, 0.5, 0.3, 0.5, 0.3, 0.5, 0.3};
  std::vector<float> low(high.size());
  for (size_t i = 0; i < high.size(); ++i) low[i] = -high[i];
  task.goals = rl::GoalSpace(indices, low, high, envs::GoalMode::kRelative);
  return task;
}

void Fill(rl::LearnerCore& core, int steps) {
  const rl::TaskShape& s = core.task().shape;
  Rng rng(1);
  TransitionChunk chunk;
  chunk.run_id = "bench";
  chunk.actor_incarnation = 1;
  chunk.obs_dim = s.obs_dim;
  chunk.context_dim = s.context_dim;
  chunk.goal_dim = s.goal_dim;
  chunk.action_dim = s.action_dim;
  const int chunk_steps = 100;
  for (int c = 0; c < steps / chunk_steps; ++c) {
    chunk.Resize(chunk_steps, 0);
    chunk.seq = c;
    for (auto* v : {&chunk.obs, &chunk.next_obs, &chunk.context, &chunk.next_context, &chunk.goal,
                    &chunk.action, &chunk.reward}) {
      for (float& x : *v) x = static_cast<float>(rng.Uniform(-1, 1));
    }
    for (int t = 0; t < chunk_steps; ++t) chunk.period_start[t] = t % 10 == 0;
    core.Ingest(chunk);
  }
}

std::unique_ptr<rl::LearnerCore> FilledCore(nn::Precision precision) {
  rl::RlConfig config;
  config.algo = rl::Algo::kCher;
  config.batch_size = 128;
  config.lambda = 0.005;
  // the form bench/torch_learner.py writes, so both columns do the same math
  config.cg_form = rl::CooperativeGradientForm::kPaper;
  config.worker.precision = precision;
  config.manager.precision = precision;
  auto core = std::make_unique<rl::LearnerCore>(config, AntTask());
  Fill(*core, 20000);
  return core;
}

void WorkerUpdate(rl::LearnerCore& core, rl::WorkerBatch* wb) {
  core.replay().SampleWorker(core.config().batch_size, core.rng(), wb);
  core.worker().UpdateCritics(wb->state, wb->action, wb->reward, wb->next_state, wb->not_done,
                              core.rng());
  core.worker().UpdateActor(wb->state);
  core.worker().UpdateTargets();
}

namespace {

// Updates per second of the manager: sample, both manager critics, the CHER actor step (paper
// form), targets.
double ManagerUpdatesPerSecond(rl::LearnerCore& core, const BenchOptions& timing) {
  rl::ManagerBatch mb;
  rl::Td3& manager = *core.manager();
  const int batch = core.config().batch_size;
  return 1.0 / MedianSecondsPerCall(timing, [&] {
           core.replay().SampleManager(batch, core.rng(), &mb);
           manager.UpdateCritics(mb.state, mb.goal, mb.reward, mb.next_state, mb.not_done,
                                 core.rng());
           core.ManagerActorLoss(mb, core.config().lambda, /*with_grad=*/true);
           manager.ApplyActorGrads();
           manager.UpdateTargets();
         });
}

// The rows at `threads` nn threads, named with the `_<N>threads` suffix; the bf16 rows
// (`…_b128_bf16_<N>threads`) where this CPU runs bf16.
void AddRowsAtThreads(const BenchOptions& options, int threads, std::vector<BenchRow>* rows) {
  nn::SetThreads(threads);
  const std::unique_ptr<rl::LearnerCore> core = FilledCore(nn::Precision::kFp32);
  // appended, not `"_" + to_string(…)`: GCC 12 warns falsely (-Wrestrict) on that form
  std::string suffix = "_";
  suffix += std::to_string(threads);
  suffix += "threads";
  // a thread's CPU clock leaves out the pool's work: the threaded figures are wall time always
  BenchOptions timing = options;
  if (threads > 1 && timing.thread_cpu_time) {
    std::fprintf(stderr, "cher-bench learner: the %d-thread rows are timed in wall time\n",
                 threads);
    timing.thread_cpu_time = false;
  }

  std::fprintf(stderr, "cher-bench learner: worker_update_b128%s\n", suffix.c_str());
  rl::WorkerBatch wb;
  const auto worker_update = [&] { WorkerUpdate(*core, &wb); };
  const double worker_s = MedianSecondsPerCall(timing, worker_update);
  rows->push_back({"worker_update_b128" + suffix, 1.0 / worker_s, std::nullopt, Unit::kPerS});
  if (threads > 1) {
    // the tuner's pick above, and each schedule forced (no reference: ours against ours)
    std::fprintf(stderr, "cher-bench learner: the tuner kept the %s schedule\n",
                 rl::UpdateScheduleName(core->worker().tuner().chosen()));
    for (const rl::UpdateSchedule schedule :
         {rl::UpdateSchedule::kSplit, rl::UpdateSchedule::kOwned}) {
      const std::string name =
          "worker_update_b128" + suffix + "_" + rl::UpdateScheduleName(schedule);
      std::fprintf(stderr, "cher-bench learner: %s\n", name.c_str());
      core->worker().ForceSchedule(schedule);
      rows->push_back(
          {name, 1.0 / MedianSecondsPerCall(timing, worker_update), std::nullopt, Unit::kPerS});
    }
    core->worker().ForceSchedule(std::nullopt);
  }

  std::fprintf(stderr, "cher-bench learner: manager_cher_update_b128%s\n", suffix.c_str());
  rows->push_back({"manager_cher_update_b128" + suffix, ManagerUpdatesPerSecond(*core, timing),
                   std::nullopt, Unit::kPerS});

  if (!nn::Bf16Available()) {
    std::fprintf(stderr, "cher-bench learner: no bf16 products here; the _bf16 rows left out\n");
  } else {
    const std::unique_ptr<rl::LearnerCore> bf16 = FilledCore(nn::Precision::kBf16);
    std::fprintf(stderr, "cher-bench learner: worker_update_b128_bf16%s\n", suffix.c_str());
    const double bf16_worker_s = MedianSecondsPerCall(timing, [&] { WorkerUpdate(*bf16, &wb); });
    rows->push_back(
        {"worker_update_b128_bf16" + suffix, 1.0 / bf16_worker_s, std::nullopt, Unit::kPerS});
    std::fprintf(stderr, "cher-bench learner: manager_cher_update_b128_bf16%s\n", suffix.c_str());
    rows->push_back({"manager_cher_update_b128_bf16" + suffix,
                     ManagerUpdatesPerSecond(*bf16, timing), std::nullopt, Unit::kPerS});
  }
  nn::SetThreads(1);
}

const BenchRow& Row(const std::vector<BenchRow>& rows, const std::string& name) {
  for (const BenchRow& row : rows) {
    if (row.name == name) return row;
  }
  CHER_THROW_UNLESS(false, "cher-bench learner: no row ", name);
}

}  // namespace

// One Ant critic's parameters (≈ 80 000 floats) rewritten as Adam or Polyak does (read, modify,
// store), right after another thread has read them all, as the other half of a split product
// does, in microseconds; then the same rewrite again, its lines now only in this core's cache
// (local_params_rewrite_*). Their ratio is what keeping a network's data on one core is worth on
// this machine (no reference column: nothing of ours against a peer).
void AddParamsRewriteRows(const std::string& prefix, std::vector<BenchRow>* rows) {
  constexpr size_t kFloats = 80 * 1024;
  constexpr int kRounds = 2000;
  std::vector<float> params(kFloats, 1.f);
  std::atomic<int> turn{0};  // 0: the rewriter's turn, 1: the reader's
  std::atomic<float> sink{0.f};
  std::thread reader([&] {
    for (int r = 0; r < kRounds; ++r) {
      while (turn.load(std::memory_order_acquire) != 1) {
      }
      float sum = 0.f;
      for (size_t i = 0; i < kFloats; i += 16) sum += params[i];  // one float a cache line
      sink.store(sum, std::memory_order_relaxed);
      turn.store(0, std::memory_order_release);
    }
  });
  using Clock = std::chrono::steady_clock;
  Clock::duration shared{}, own{};
  for (int r = 0; r < kRounds; ++r) {
    while (turn.load(std::memory_order_acquire) != 0) {
    }
    const auto start = Clock::now();
    for (float& p : params) p = 0.5f * p + 1.f;
    const auto middle = Clock::now();
    for (float& p : params) p = 0.5f * p + 1.f;
    own += Clock::now() - middle;
    shared += middle - start;
    turn.store(1, std::memory_order_release);
  }
  reader.join();
  const auto us = [](Clock::duration d) {
    return std::chrono::duration<double, std::micro>(d).count() / kRounds;
  };
  rows->push_back({prefix + "shared_params_rewrite_320KiB", us(shared), std::nullopt, Unit::kUs});
  rows->push_back({prefix + "local_params_rewrite_320KiB", us(own), std::nullopt, Unit::kUs});
}

// HIRO's off-policy correction of one manager batch of 128 whole periods (8 candidate goals × 10
// steps through the Ant worker's actor, at 1 nn thread), in ms: what HIRO's manager update costs
// beyond HRL's, every 10 steps. No reference: ours alone. Passes over several periods at once
// (160 to all 10 240 columns) were tried on 2026-12-25 beside two campaign runs: 0.6-1.2× the
// pass per period, no clear gain, so Relabel keeps one pass per period.
void AddHiroRelabelRow(const BenchOptions& options, std::vector<BenchRow>* rows) {
  std::fprintf(stderr, "cher-bench learner: hiro_relabel_b128\n");
  nn::SetThreads(1);
  rl::RlConfig config;
  config.algo = rl::Algo::kHiro;
  config.batch_size = 128;
  rl::LearnerCore core(config, AntTask());
  Fill(core, 20000);
  const rl::TaskSpec& task = core.task();
  std::vector<float> sigma(task.shape.action_dim);
  for (size_t d = 0; d < sigma.size(); ++d) {
    sigma[d] = static_cast<float>(config.hiro_action_noise * 0.5 *
                                  (task.action_high[d] - task.action_low[d]));
  }
  rl::HiroRelabeler relabeler(task.shape, task.goals, config.meta_period, config.hiro_candidates,
                              sigma);
  rl::ManagerBatch stored;
  core.replay().SampleManager(config.batch_size, core.rng(), &stored, /*whole_periods=*/true);
  nn::Mlp& actor = core.worker().actor();
  const rl::WorkerPolicy policy = [&actor](const nn::Matrix& state, nn::Matrix* action) {
    *action = actor.Forward(state);
  };
  rl::ManagerBatch batch = stored;
  const double seconds = MedianSecondsPerCall(options, [&] {
    batch.goal = stored.goal;
    relabeler.Relabel(&batch, policy, core.rng());
  });
  rows->push_back({"hiro_relabel_b128", 1e3 * seconds, std::nullopt, Unit::kMs});
}

std::vector<BenchRow> RunLearnerSuite(const BenchOptions& options) {
  std::vector<BenchRow> rows;
  const int cpus = AvailableCpus();
  std::vector<int> timed;  // the counts whose rows were made
  for (const int threads : options.learner_threads) {
    // only the default's 2 can exceed the mask: a list the user names is checked when read
    if (threads > cpus) {
      std::fprintf(stderr,
                   "cher-bench learner: %d CPU%s in this process's affinity mask; the "
                   "%d-thread rows are left out\n",
                   cpus, cpus == 1 ? "" : "s", threads);
      continue;
    }
    AddRowsAtThreads(options, threads, &rows);
    timed.push_back(threads);
  }
  // ours at N threads against ours at 1: the reference column holds the 1-thread figure. The
  // 2-thread row keeps the name it has always had; the others say their count.
  if (!timed.empty() && timed.front() == 1) {
    for (const int threads : timed) {
      if (threads == 1) continue;
      const std::string count = std::to_string(threads);
      rows.push_back({threads == 2 ? std::string("threads_speedup_worker_update_b128")
                                   : "threads_speedup_worker_update_b128_" + count + "threads",
                      Row(rows, "worker_update_b128_" + count + "threads").ours,
                      Row(rows, "worker_update_b128_1threads").ours, Unit::kPerS});
    }
  }
  AddHiroRelabelRow(options, &rows);
  if (cpus >= 2) {
    std::fprintf(stderr, "cher-bench learner: shared_params_rewrite_320KiB\n");
    AddParamsRewriteRows("", &rows);
  }
  return rows;
}

}  // namespace cher::bench
