// cher-bench learner: one worker TD3 update and one manager CHER update at batch 128 with the Ant
// shapes, beside the same math in PyTorch (bench/torch_learner.py).
#include <cstdio>

#include "bench/suites.h"
#include "bench/timing.h"
#include "common/rl/learner_core.h"

namespace cher::bench {
namespace {

// The Ant task as the learner sees it: worker obs 30, manager extras 2 (target), goal = qpos[0:15]
// with DESIGN.md §7's ranges, 8 motors at ±30.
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

// Synthetic chunks of the right shape, whole periods of 10, so the replay holds `steps` steps.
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

}  // namespace

std::vector<BenchRow> RunLearnerSuite(const BenchOptions& options) {
  rl::RlConfig config;
  config.algo = rl::Algo::kCher;
  config.batch_size = 128;
  config.lambda = 0.005;
  rl::LearnerCore core(config, AntTask());
  Fill(core, 20000);
  std::vector<BenchRow> rows;

  std::fprintf(stderr, "cher-bench learner: worker_update_b128\n");
  rl::WorkerBatch wb;
  const double worker_s = MedianSecondsPerCall(options, [&] {
    // one full TD3 step: sample, both critics, actor, targets
    core.replay().SampleWorker(config.batch_size, core.rng(), &wb);
    core.worker().UpdateCritics(wb.state, wb.action, wb.reward, wb.next_state, wb.not_done,
                                core.rng());
    core.worker().UpdateActor(wb.state);
    core.worker().UpdateTargets();
  });
  rows.push_back({"worker_update_b128", 1.0 / worker_s, std::nullopt, Unit::kPerS});

  std::fprintf(stderr, "cher-bench learner: manager_cher_update_b128\n");
  rl::ManagerBatch mb;
  rl::Td3& manager = *core.manager();
  const double manager_s = MedianSecondsPerCall(options, [&] {
    // sample, both manager critics, the CHER actor step (paper form), targets
    core.replay().SampleManager(config.batch_size, core.rng(), &mb);
    manager.UpdateCritics(mb.state, mb.goal, mb.reward, mb.next_state, mb.not_done, core.rng());
    core.ManagerActorLoss(mb, config.lambda, /*with_grad=*/true);
    manager.ApplyActorGrads();
    manager.UpdateTargets();
  });
  rows.push_back({"manager_cher_update_b128", 1.0 / manager_s, std::nullopt, Unit::kPerS});
  return rows;
}

}  // namespace cher::bench
