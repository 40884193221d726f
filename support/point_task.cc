#include "support/point_task.h"

#include <algorithm>
#include <cmath>

#include "common/util/check.h"
#include "common/util/rng.h"

namespace cher::support {

PointTask::PointTask(const PointTaskConfig& config) : config_(config) {
  spec_.name = "point-task";
  spec_.obs_dim = 2;
  spec_.context_dim = 2;
  spec_.action_low = {-1.0, -1.0};
  spec_.action_high = {1.0, 1.0};
  spec_.goal_indices = {0, 1};
  spec_.goal_low = {-1.0, -1.0};
  spec_.goal_high = {1.0, 1.0};
  spec_.goal_mode = envs::GoalMode::kRelative;
  spec_.horizon = config.horizon;
  spec_.info_names = {"success"};
  spec_.eval_targets = {{0.6, 0.6}, {-0.6, 0.6}, {0.0, -0.6}};
}

void PointTask::SetEvalTarget(int index) {
  CHER_THROW_UNLESS(index >= -1 && index < static_cast<int>(spec_.eval_targets.size()),
                    "eval target ", index, " out of range [-1, ", spec_.eval_targets.size(), ")");
  eval_target_ = index;
}

void PointTask::Reset(uint64_t seed, envs::Observation* obs) {
  Rng rng(seed);
  const double a = config_.arena;
  if (eval_target_ >= 0) {
    position_ = {0.0, 0.0};
    target_ = {spec_.eval_targets[eval_target_][0], spec_.eval_targets[eval_target_][1]};
  } else {
    position_ = {rng.Uniform(-a, a), rng.Uniform(-a, a)};
    target_ = {rng.Uniform(-a, a), rng.Uniform(-a, a)};
  }
  t_ = 0;
  info_[0] = Distance() < config_.success_radius ? 1.0 : 0.0;
  Observe(obs);
}

envs::StepOutcome PointTask::Step(std::span<const double> action, envs::Observation* obs) {
  CHER_THROW_UNLESS(action.size() == 2, "point-task action has ", action.size(),
                    " values, expected 2");
  bool clipped = false;
  for (int i = 0; i < 2; ++i) {
    CHER_THROW_UNLESS(std::isfinite(action[i]), "point-task action ", i, " is not finite");
    const double v = std::clamp(action[i], -1.0, 1.0);
    clipped |= v != action[i];
    position_[i] = std::clamp(position_[i] + config_.max_step * v, -config_.arena, config_.arena);
  }
  clipped_ += clipped;
  ++t_;
  envs::StepOutcome out;
  out.reward = -Distance();
  info_[0] = Distance() < config_.success_radius ? 1.0 : 0.0;
  if (t_ >= config_.horizon) {
    out.truncated = true;
    out.truncation_reason = "horizon";
  }
  Observe(obs);
  return out;
}

double PointTask::Distance() const {
  return std::hypot(position_[0] - target_[0], position_[1] - target_[1]);
}

void PointTask::Observe(envs::Observation* obs) const {
  obs->worker[0] = position_[0];
  obs->worker[1] = position_[1];
  obs->context[0] = target_[0];
  obs->context[1] = target_[1];
}

}  // namespace cher::support
