#pragma once
/// @file
/// A tiny analytic task for tests and benchmarks (no simulator): a point in the plane must reach
/// a target with bounded-velocity actions.

#include <array>

#include "common/envs/env.h"

namespace cher::support {

/// Options of PointTask.
struct PointTaskConfig {
  int horizon = 50;              ///< steps per episode
  double max_step = 0.1;         ///< displacement per step at full action
  double arena = 1.0;            ///< positions are clamped to [−arena, arena]²
  double success_radius = 0.15;  ///< success: within this distance at the final step
};

/// The point task: worker observation (x, y), context = target (tx, ty), action = velocity in
/// [−1, 1]² times max_step, reward −‖p − target‖, relative goals on (x, y) within ±1, truncated
/// at the horizon. Start and target are uniform in the arena (eval: fixed targets).
class PointTask final : public envs::Environment {
 public:
  explicit PointTask(const PointTaskConfig& config = {});

  const envs::EnvSpec& spec() const override { return spec_; }
  void Reset(uint64_t seed, envs::Observation* obs) override;
  envs::StepOutcome Step(std::span<const double> action, envs::Observation* obs) override;
  std::span<const double> info() const override { return info_; }
  void SetEvalTarget(int index) override;
  int64_t clipped_actions() const override { return clipped_; }
  int64_t simulator_faults() const override { return 0; }

 private:
  void Observe(envs::Observation* obs) const;
  double Distance() const;

  PointTaskConfig config_;
  envs::EnvSpec spec_;
  std::array<double, 2> position_{};
  std::array<double, 2> target_{};
  std::array<double, 1> info_{};  // success
  int t_ = 0;
  int eval_target_ = -1;
  int64_t clipped_ = 0;
};

}  // namespace cher::support
