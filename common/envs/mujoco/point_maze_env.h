#pragma once
/// @file
/// Point Maze: a point mass in the U-maze, the fast task for tests, the quickstart and smoke runs.

#include <array>

#include "common/envs/mujoco/mujoco_environment.h"

namespace cher::envs {

/// A point mass (x, y slide joints, velocity servos with speed ≤ 5 per second) in the U-maze of
/// Ant Maze scaled to 2-unit blocks: start (0, 0), evaluation targets (4, 0), (4, 4), (0, 4),
/// training targets uniform in [−1, 5]². Action: desired velocity / 5, in [−1, 1]². Observation
/// (x, y, vx, vy); context the target; goals (x, y) relative within ±4; reward −distance; success
/// within option "success_radius" (default 1). Environment step 0.1 s (2 × 0.05 s Euler steps),
/// horizon 50.
class PointMazeEnv final : public MujocoEnvironment {
 public:
  /// Side of one maze block.
  static constexpr double kBlockSize = 2.0;

  /// Radius of the point's collision sphere.
  static constexpr double kRadius = 0.25;

  /// Top speed per axis, units per second.
  static constexpr double kMaxSpeed = 5.0;

  /// Builds the task. @throws cher::Error for a bad option.
  explicit PointMazeEnv(const EnvOptions& options);

  /// The episode's target.
  std::array<double, 2> target() const { return target_; }

 protected:
  void ResetTask(Rng& rng) override;
  void SetControls(std::span<const double> action) override;
  void EvaluateStep(StepOutcome* out) override;
  void UpdateInfo() override;
  void WriteObservation(Observation* obs) const override;

 private:
  double success_radius_ = 1.0;
  std::array<double, 2> target_{};
};

}  // namespace cher::envs
