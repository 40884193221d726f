#pragma once
/// @file
/// The part every MuJoCo task shares: action checks, the frame-skipped step with simulator-fault
/// handling, the horizon, seeding, evaluation targets and option parsing. MuJoCo itself stays
/// behind a forward declaration, so including this header needs no MuJoCo.

#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "common/envs/env.h"
#include "common/envs/mujoco/maze_layout.h"

namespace cher {
class Rng;
}  // namespace cher

namespace cher::envs {
namespace internal {
class MujocoSim;
}  // namespace internal

/// Base of the MuJoCo environments. A task fills in the hooks; the step itself is here.
class MujocoEnvironment : public Environment {
 public:
  ~MujocoEnvironment() override;

  const EnvSpec& spec() const override { return spec_; }
  void Reset(uint64_t seed, Observation* obs) override;
  StepOutcome Step(std::span<const double> action, Observation* obs) override;
  std::span<const double> info() const override { return info_; }
  void SetEvalTarget(int index) override;
  int64_t clipped_actions() const override { return clipped_actions_; }
  int64_t simulator_faults() const override { return simulator_faults_; }

  /// The MJCF text the model was compiled from (the benchmark's raw reference loads it too).
  const std::string& model_xml() const { return model_xml_; }

  /// The static boxes of the compiled model (geoms of the world body): the walls, as the layout
  /// figures draw them.
  std::vector<WallBox> WallBoxes() const;

  /// mj_step calls per environment step.
  int frame_skip() const { return frame_skip_; }

  /// Steps taken since the last reset.
  int elapsed_steps() const { return elapsed_steps_; }

  /// The generalised positions (MuJoCo's qpos), for tests.
  std::span<const double> qpos() const;

  /// The generalised velocities (MuJoCo's qvel), for tests.
  std::span<const double> qvel() const;

  /// The controls MuJoCo received in the last step (after clipping and scaling).
  std::span<const double> ctrl() const;

  /// The state the last reset wrote before MuJoCo's forward pass, which renormalises the free
  /// joint's quaternion in place (not idempotently to the last bit): a bare simulator started
  /// from these values repeats the episode exactly, one started from qpos() may not.
  std::span<const double> reset_qpos() const { return reset_qpos_; }
  /// The velocities of that state.
  std::span<const double> reset_qvel() const { return reset_qvel_; }

  /// Test hook: overwrites the state, recomputes the info values (without reward) and writes the
  /// observation, as if the simulator had arrived there. @throws cher::Error for wrong sizes.
  void SetStateForTest(std::span<const double> qpos, std::span<const double> qvel,
                       Observation* obs);

 private:
  friend class OffscreenRenderer;  // draws the live simulator state

 protected:
  /// `params` holds every option the task knows with its default; `options.params` may override
  /// them. @throws cher::Error naming an unknown key and listing the known ones, or for a bad
  /// horizon or reward scale.
  MujocoEnvironment(EnvSpec spec, std::string model_xml, int frame_skip,
                    std::map<std::string, double> params, const EnvOptions& options);

  /// The value of option `key` (a default or the override).
  double param(const std::string& key) const { return params_.at(key); }

  /// Writes the episode's initial state and task (targets, objects) after mj_resetData.
  virtual void ResetTask(Rng& rng) = 0;

  /// Turns a clipped action into MuJoCo controls.
  virtual void SetControls(std::span<const double> action) = 0;

  /// After a sound step: the reward and whether the episode ended (done); updates info_.
  virtual void EvaluateStep(StepOutcome* out) = 0;

  /// Recomputes info_ from the current state without giving reward (after reset or a test hook).
  virtual void UpdateInfo() = 0;

  /// Writes the worker observation and context from the current state.
  virtual void WriteObservation(Observation* obs) const = 0;

  /// Whether contact forces are computed after each step (for the observation).
  void set_contact_forces(bool on) { contact_forces_ = on; }

  /// The simulator.
  internal::MujocoSim& sim() { return *sim_; }

  /// The simulator, read-only.
  const internal::MujocoSim& sim() const { return *sim_; }

  /// The selected evaluation target, or -1 for the training distribution.
  int eval_index() const { return eval_index_; }

  EnvSpec spec_;                        ///< fixed facts, filled by the task's constructor
  std::vector<double> info_;            ///< values named by spec_.info_names
  std::vector<double> clipped_action_;  ///< the last action after clipping (action_dim values)

 private:
  std::unique_ptr<internal::MujocoSim> sim_;
  std::string model_xml_;
  std::map<std::string, double> params_;
  std::vector<double> reset_qpos_;
  std::vector<double> reset_qvel_;
  int frame_skip_ = 1;
  int elapsed_steps_ = 0;
  int eval_index_ = -1;
  int success_index_ = 0;
  bool contact_forces_ = false;
  int64_t clipped_actions_ = 0;
  int64_t simulator_faults_ = 0;
};

}  // namespace cher::envs
