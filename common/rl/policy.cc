#include "common/rl/policy.h"

#include <algorithm>

#include "common/rl/manager_input.h"
#include "common/util/check.h"

namespace cher::rl {

nn::MlpShape WorkerActorShape(const RlConfig& config, const TaskSpec& task) {
  nn::MlpShape shape;
  shape.input_dim =
      task.shape.obs_dim + (config.hierarchical() ? task.shape.goal_dim : task.shape.context_dim);
  shape.hidden = config.worker.hidden;
  shape.output_dim = task.shape.action_dim;
  shape.output = nn::OutputActivation::kTanhScaled;
  shape.output_low = task.action_low;
  shape.output_high = task.action_high;
  return shape;
}

nn::MlpShape ManagerActorShape(const RlConfig& config, const TaskSpec& task) {
  nn::MlpShape shape;
  shape.input_dim = ManagerStateDim(task);
  shape.conv = ManagerConv(task);
  shape.hidden = config.manager.hidden;
  shape.output_dim = task.shape.goal_dim;
  shape.output = nn::OutputActivation::kTanhScaled;
  shape.output_low = task.goals.low();
  shape.output_high = task.goals.high();
  return shape;
}

ActingPolicy::ActingPolicy(const RlConfig& config, const TaskSpec& task,
                           const ExplorationConfig& exploration)
    : config_(config),
      task_(task),
      exploration_(exploration),
      worker_(WorkerActorShape(config, task)),
      goal_(task.shape.goal_dim, 0.f),
      next_goal_(task.shape.goal_dim, 0.f),
      worker_in_(worker_.input_dim(), 0.f) {
  if (config.hierarchical()) {
    manager_.emplace(ManagerActorShape(config, task));
    manager_in_.assign(manager_->input_dim(), 0.f);
  }
}

void ActingPolicy::SetWeights(const WeightsVersion& weights) {
  auto load = [&weights](const char* name, nn::Mlp* net) {
    for (size_t i = 0; i < weights.net_names.size(); ++i) {
      if (weights.net_names[i] != name) continue;
      CHER_THROW_UNLESS(static_cast<int64_t>(weights.net_params[i].size()) == net->num_params(),
                        "weights for ", name, " have ", weights.net_params[i].size(),
                        " parameters, this actor's network has ", net->num_params());
      net->SetParams(weights.net_params[i]);
      return;
    }
    CHER_THROW_UNLESS(false, "weights version ", weights.version, " has no network '", name, "'");
  };
  load("worker_actor", &worker_);
  if (manager_) load("manager_actor", &*manager_);
}

void ActingPolicy::Explore(ActMode mode, const std::vector<float>& low,
                           const std::vector<float>& high, Rng& rng, float* values) const {
  for (size_t i = 0; i < low.size(); ++i) {
    if (mode == ActMode::kRandom) {
      values[i] = static_cast<float>(rng.Uniform(low[i], high[i]));
    } else if (mode == ActMode::kNoisy) {
      const double half = 0.5 * (high[i] - low[i]);
      values[i] =
          std::clamp(static_cast<float>(values[i] + rng.Normal() * exploration_.noise * half),
                     low[i], high[i]);
    }
  }
}

bool ActingPolicy::Act(const float* obs, const float* context, ActMode mode, Rng& rng,
                       float* action, const uint8_t* image) {
  const TaskShape& s = task_.shape;
  const bool period_start = t_ % config_.meta_period == 0;
  std::copy_n(obs, s.obs_dim, worker_in_.begin());
  if (manager_) {
    if (period_start) {
      CHER_DEMAND(image != nullptr || task_.image.size() == 0);
      ManagerInput(task_, image, obs, context, manager_in_.data());
      if (mode != ActMode::kRandom) manager_->Infer(manager_in_, goal_);
      Explore(mode, task_.goals.low(), task_.goals.high(), rng, goal_.data());
      tested_ = config_.algo == Algo::kHac && mode == ActMode::kNoisy &&
                rng.Uniform() < config_.hac_test_rate;
    }
    std::copy(goal_.begin(), goal_.end(), worker_in_.begin() + s.obs_dim);
  } else {
    std::copy_n(context, s.context_dim, worker_in_.begin() + s.obs_dim);
  }
  std::span<float> out(action, static_cast<size_t>(s.action_dim));
  if (mode != ActMode::kRandom) worker_.Infer(worker_in_, out);
  Explore(tested_ ? ActMode::kDeterministic : mode, task_.action_low, task_.action_high, rng,
          action);
  ++t_;
  return period_start;
}

void ActingPolicy::Advance(const float* obs, const float* next_obs) {
  if (!manager_) return;
  task_.goals.Transition(obs, goal_.data(), next_obs, next_goal_.data());
  goal_.swap(next_goal_);
}

}  // namespace cher::rl
