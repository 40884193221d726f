#pragma once
/// @file
/// The Ant task's learner as the learner and precision suites set it up (bench/learner_suite.cc).

#include <memory>

#include "common/nn/precision.h"
#include "common/rl/learner_core.h"

namespace cher::bench {

/// The Ant task as the learner sees it: worker obs 30, manager extras 2 (target), goal =
/// qpos[0:15] with DESIGN.md §7's ranges, 8 motors at ±30.
rl::TaskSpec AntTask();

/// Ingests synthetic chunks of the right shape into `core`, whole periods of 10, so that its replay
/// holds `steps` steps (the same chunks every call).
void Fill(rl::LearnerCore& core, int steps);

/// The learner core the learner rows time: the Ant task's CHER hierarchy at batch 128 (the
/// cooperative gradient in the paper form, as bench/torch_learner.py writes it), its networks at
/// `precision`, its replay filled with 20 000 steps.
std::unique_ptr<rl::LearnerCore> FilledCore(nn::Precision precision);

/// One full TD3 step of the worker: sample a batch into `wb`, both critics, actor, targets.
void WorkerUpdate(rl::LearnerCore& core, rl::WorkerBatch* wb);

}  // namespace cher::bench
