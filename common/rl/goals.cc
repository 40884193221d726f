#include "common/rl/goals.h"

#include <cmath>

#include "common/util/check.h"

namespace cher::rl {

GoalSpace::GoalSpace(std::vector<int> indices, std::vector<float> low, std::vector<float> high,
                     envs::GoalMode mode)
    : indices_(std::move(indices)), low_(std::move(low)), high_(std::move(high)), mode_(mode) {
  CHER_THROW_UNLESS(low_.size() == indices_.size() && high_.size() == indices_.size(),
                    "goal space has ", indices_.size(), " indices but ", low_.size(), " lower and ",
                    high_.size(), " upper bounds");
  for (size_t i = 0; i < indices_.size(); ++i) {
    CHER_THROW_UNLESS(low_[i] < high_[i], "goal bound ", i, " is empty: [", low_[i], ", ", high_[i],
                      "]");
  }
}

GoalSpace GoalSpace::FromSpec(const envs::EnvSpec& spec) {
  return GoalSpace(
      spec.goal_indices, std::vector<float>(spec.goal_low.begin(), spec.goal_low.end()),
      std::vector<float>(spec.goal_high.begin(), spec.goal_high.end()), spec.goal_mode);
}

void GoalSpace::Transition(const float* s, const float* g, const float* s_next,
                           float* g_next) const {
  for (int i = 0; i < dim(); ++i) {
    const int j = indices_[i];
    g_next[i] = mode_ == envs::GoalMode::kRelative ? s[j] + g[i] - s_next[j] : g[i];
  }
}

float GoalSpace::Residual(const float* s, const float* g, const float* s_next, int i) const {
  const int j = indices_[i];
  return mode_ == envs::GoalMode::kRelative ? s[j] + g[i] - s_next[j] : g[i] - s_next[j];
}

float GoalSpace::IntrinsicReward(const float* s, const float* g, const float* s_next) const {
  float sum = kEpsilon;
  for (int i = 0; i < dim(); ++i) {
    const float d = Residual(s, g, s_next, i);
    sum += d * d;
  }
  return -std::sqrt(sum);
}

float GoalSpace::IntrinsicRewardAndGrad(const float* s, const float* g, const float* s_next,
                                        float* grad_g) const {
  // d/dg of −sqrt(Σ d² + ε) is −d / sqrt(Σ d² + ε), in both modes (d is linear in g with slope 1)
  float sum = kEpsilon;
  for (int i = 0; i < dim(); ++i) {
    const float d = Residual(s, g, s_next, i);
    grad_g[i] = d;
    sum += d * d;
  }
  const float norm = std::sqrt(sum);
  for (int i = 0; i < dim(); ++i) grad_g[i] = -grad_g[i] / norm;
  return -norm;
}

}  // namespace cher::rl
