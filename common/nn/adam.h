#pragma once
/// @file
/// Adam over a flat parameter vector.

#include <cstdint>

#include "common/nn/mlp.h"

namespace cher::nn {

/// Adam's hyperparameters (Kingma & Ba); TD3 uses learning_rate 3e-4.
struct AdamConfig {
  float learning_rate = 3e-4f;
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float epsilon = 1e-8f;
};

/// Adam: m ← β1·m + (1−β1)·g, v ← β2·v + (1−β2)·g², p ← p − lr·m̂/(sqrt(v̂) + ε) with the
/// bias-corrected m̂ = m/(1−β1^t), v̂ = v/(1−β2^t).
class Adam {
 public:
  /// An optimizer for `num_params` parameters, its moments zero and its step count 0.
  Adam(int64_t num_params, const AdamConfig& config = {});

  /// One step on `params` with gradients `grads` (both num_params values).
  /// @throws cher::Error on a size mismatch.
  void Step(const Eigen::Ref<const Vector>& grads, Eigen::Ref<Vector> params);

  const AdamConfig& config() const { return config_; }
  int64_t step_count() const { return step_count_; }
  /// The moments, for checkpoints (set together with set_state).
  const Vector& first_moment() const { return m_; }
  const Vector& second_moment() const { return v_; }
  /// Restores moments and step count saved from another Adam of the same size.
  void set_state(const Vector& m, const Vector& v, int64_t step_count);

 private:
  AdamConfig config_;
  Vector m_;
  Vector v_;
  int64_t step_count_ = 0;
};

}  // namespace cher::nn
