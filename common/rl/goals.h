#pragma once
/// @file
/// The manager's goal space: which worker-observation entries a goal refers to, its bounds, the
/// goal transition h and the worker's intrinsic reward (paper appendix D, DESIGN.md §6).

#include <vector>

#include <Eigen/Core>

#include "common/envs/env.h"

namespace cher::rl {

/// Goal space and the functions defined on it. All quantities are in goal units (never on
/// normalised observations).
class GoalSpace {
 public:
  GoalSpace() = default;
  GoalSpace(std::vector<int> indices, std::vector<float> low, std::vector<float> high,
            envs::GoalMode mode);
  /// The goal space an environment declares.
  static GoalSpace FromSpec(const envs::EnvSpec& spec);

  int dim() const { return static_cast<int>(indices_.size()); }
  envs::GoalMode mode() const { return mode_; }
  const std::vector<int>& indices() const { return indices_; }
  const std::vector<float>& low() const { return low_; }
  const std::vector<float>& high() const { return high_; }

  /// h(s, g, s'): s + g − s' over the goal indices (relative) or g (absolute).
  void Transition(const float* s, const float* g, const float* s_next, float* g_next) const;

  /// r_w(s, g, s') = −sqrt(‖s + g − s'‖² + ε) (relative) or −sqrt(‖g − s'‖² + ε) (absolute).
  float IntrinsicReward(const float* s, const float* g, const float* s_next) const;

  /// Intrinsic reward and its gradient with respect to g (dim() values written to grad_g).
  float IntrinsicRewardAndGrad(const float* s, const float* g, const float* s_next,
                               float* grad_g) const;

  /// ε inside the square root, so the gradient exists where the goal is met exactly.
  static constexpr float kEpsilon = 1e-6f;

 private:
  // The per-index difference the reward measures: (s + g − s') or (g − s').
  float Residual(const float* s, const float* g, const float* s_next, int i) const;

  std::vector<int> indices_;
  std::vector<float> low_;
  std::vector<float> high_;
  envs::GoalMode mode_ = envs::GoalMode::kRelative;
};

}  // namespace cher::rl
