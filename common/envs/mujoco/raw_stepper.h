#pragma once
/// @file
/// The bare reference for an environment's cost: its model stepped with no environment logic.

#include <memory>
#include <span>
#include <utility>

namespace cher::envs {
namespace internal {
class MujocoSim;
}  // namespace internal

class MujocoEnvironment;

/// An environment's model stepped bare: frame_skip × mj_step per call with no environment logic,
/// the reference for the environment's overhead.
class RawStepper {
 public:
  /// Compiles the model of `env` (its model_xml) afresh.
  explicit RawStepper(const MujocoEnvironment& env);
  ~RawStepper();

  /// Controls per step.
  int ctrl_dim() const;

  /// The control range of actuator `i` (low, high).
  std::pair<double, double> ctrl_range(int i) const;

  /// mj_resetData then mj_forward.
  void Reset();

  /// mj_resetData, then the given state, then mj_forward. @pre sizes nq and nv.
  void SetState(std::span<const double> qpos, std::span<const double> qvel);

  /// The positions after the last step (to compare trajectories).
  std::span<const double> qpos() const;

  /// Writes `ctrl` and runs frame_skip mj_steps. @pre ctrl.size() == ctrl_dim().
  void Step(std::span<const double> ctrl);

 private:
  std::unique_ptr<internal::MujocoSim> sim_;
  int frame_skip_ = 1;
};

}  // namespace cher::envs
