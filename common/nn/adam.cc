#include "common/nn/adam.h"

#include <cmath>

#include "common/nn/kernels.h"
#include "common/util/check.h"

namespace cher::nn {

Adam::Adam(int64_t num_params, const AdamConfig& config) : config_(config) {
  CHER_THROW_UNLESS(num_params >= 0, "Adam needs a non-negative parameter count, got ", num_params);
  m_ = Vector::Zero(num_params);
  v_ = Vector::Zero(num_params);
}

void Adam::Step(const Eigen::Ref<const Vector>& grads, Eigen::Ref<Vector> params) {
  CHER_THROW_UNLESS(grads.size() == m_.size() && params.size() == m_.size(), "Adam::Step expects ",
                    m_.size(), " gradients and parameters, got ", grads.size(), " and ",
                    params.size());
  ++step_count_;
  const double t = static_cast<double>(step_count_);
  const float b1 = config_.beta1, b2 = config_.beta2;
  // p ← p − lr·m̂/(sqrt(v̂) + ε) with m̂ = m/(1−β1^t), v̂ = v/(1−β2^t), in one pass over memory
  const float step = static_cast<float>(config_.learning_rate / (1.0 - std::pow(b1, t)));
  const float inv_bc2 = static_cast<float>(1.0 / (1.0 - std::pow(b2, t)));
  const float eps = config_.epsilon;
  const float* g = grads.data();
  float* p = params.data();
  float* m = m_.data();
  float* v = v_.data();
  // elementwise: split across the nn threads where it pays, the same bits either way. Captured
  // by value, so the compiler knows the stores below change none of them (and vectorises)
  auto span = [=](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const float mi = b1 * m[i] + (1.0f - b1) * g[i];
      const float vi = b2 * v[i] + (1.0f - b2) * g[i] * g[i];
      m[i] = mi;
      v[i] = vi;
      p[i] -= step * mi / (std::sqrt(vi * inv_bc2) + eps);
    }
  };
  internal::SplitElementwise(m_.size(), span);
}

void Adam::set_state(const Vector& m, const Vector& v, int64_t step_count) {
  CHER_THROW_UNLESS(m.size() == m_.size() && v.size() == v_.size(), "Adam::set_state expects ",
                    m_.size(), " moments each, got ", m.size(), " and ", v.size());
  CHER_THROW_UNLESS(step_count >= 0, "Adam::set_state needs a non-negative step count, got ",
                    step_count);
  m_ = m;
  v_ = v;
  step_count_ = step_count;
}

}  // namespace cher::nn
