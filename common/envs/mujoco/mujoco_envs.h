#pragma once
/// @file
/// The MuJoCo environments by name, for the registry, and the raw reference the benchmark and the
/// overhead test step beside them. No MuJoCo type appears here.

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "common/envs/env.h"

namespace cher::envs {
namespace internal {
class MujocoSim;
}  // namespace internal

class MujocoEnvironment;

/// Point Maze ("point-maze").
std::unique_ptr<Environment> MakePointMaze(const EnvOptions& options);

/// Ant Maze ("ant-maze").
std::unique_ptr<Environment> MakeAntMaze(const EnvOptions& options);

/// Ant Four Rooms ("ant-four-rooms").
std::unique_ptr<Environment> MakeAntFourRooms(const EnvOptions& options);

/// Ant Gather ("ant-gather").
std::unique_ptr<Environment> MakeAntGather(const EnvOptions& options);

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

  /// Writes `ctrl` and runs frame_skip mj_steps. @pre ctrl.size() == ctrl_dim().
  void Step(std::span<const double> ctrl);

 private:
  std::unique_ptr<internal::MujocoSim> sim_;
  int frame_skip_ = 1;
};

}  // namespace cher::envs
