#pragma once
/// @file
/// One stretch of an environment's experience replayed through the environment and through its
/// bare model, for the overhead test and the "envs" benchmark.

#include <cstdint>
#include <memory>
#include <vector>

#include "common/envs/mujoco/raw_stepper.h"

namespace cher::envs {

class MujocoEnvironment;

/// Seconds taken by one replay.
struct ReplayTimes {
  double env_s = 0.0;  ///< through the environment (Reset with the recorded seeds, Step)
  double raw_s = 0.0;  ///< through the bare model (recorded initial states and controls)
};

/// A recorded stretch of an environment's experience under uniform random actions, replayed
/// through the environment and through a RawStepper of its model: both do exactly the same
/// physics (same episodes, states and controls), so the difference is the environment's own cost.
class StepReplay {
 public:
  /// Records `steps` steps of `env` (which it keeps using) with actions drawn from `seed`.
  StepReplay(MujocoEnvironment& env, int64_t steps, uint64_t seed);
  ~StepReplay();

  /// Recorded steps.
  int64_t steps() const { return static_cast<int64_t>(actions_.size()); }

  /// Times one replay through the environment and one through the bare model.
  ReplayTimes Time();

  /// Whether both replays ended in the same state as the recording (bit for bit).
  bool last_replays_matched() const { return matched_; }

 private:
  struct Episode {
    int64_t first_step = 0;
    uint64_t seed = 0;
    std::vector<double> qpos;
    std::vector<double> qvel;
  };
  MujocoEnvironment& env_;
  std::unique_ptr<RawStepper> raw_;
  std::vector<std::vector<double>> actions_;
  std::vector<std::vector<double>> ctrls_;
  std::vector<Episode> episodes_;
  std::vector<double> final_qpos_;
  bool matched_ = false;
};

}  // namespace cher::envs
