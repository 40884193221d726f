#pragma once
/// @file
/// Internal: one MuJoCo model and its data, loaded from an XML string, with MuJoCo's errors and
/// warnings caught. Only the environments' sources include this header (it includes MuJoCo);
/// the public headers forward-declare MujocoSim.

#include <cstdint>
#include <string>

#include <mujoco/mujoco.h>

namespace cher::envs::internal {

/// Runs `fn(arg)` with mju_user_error routed back here: returns false, with MuJoCo's message in
/// `message` (when not null), when MuJoCo raised an error instead of letting it exit the
/// process. MuJoCo is left by a long jump, so `fn` must hold no objects with destructors.
bool CallCatchingMujocoErrors(void (*fn)(void*), void* arg, std::string* message);

/// Warnings MuJoCo reported through mju_user_warning on this thread since it started.
int64_t MujocoWarningCount();

/// A model and its data. Not thread-safe (one per environment).
class MujocoSim {
 public:
  /// Compiles `xml` through an in-memory file system. @throws cher::Error with MuJoCo's error
  /// text (naming `name`) when the model does not load.
  MujocoSim(const std::string& xml, const std::string& name);
  ~MujocoSim();
  MujocoSim(const MujocoSim&) = delete;
  MujocoSim& operator=(const MujocoSim&) = delete;

  /// The compiled model.
  const mjModel* model() const { return model_; }

  /// The simulation state.
  mjData* data() { return data_; }

  /// The simulation state, read-only.
  const mjData* data() const { return data_; }

  /// Resets the state to the model's initial one (mj_resetData), which also clears warnings.
  void ResetData();

  /// Recomputes derived quantities after the state was written. Returns nullptr, or the fault
  /// (as Step) after which the state was reset.
  const char* Forward();

  /// Advances `n` mj_steps, then computes contact forces (cfrc_ext) when `contact_forces`.
  /// Returns nullptr when the simulation is sound, else the reason — "simulator_error" (MuJoCo
  /// raised an error), "simulator_reset" (MuJoCo found a bad qpos/qvel/qacc and reset itself),
  /// "simulator_nan" (a non-finite position or velocity) — after which the state has been reset.
  const char* Step(int n, bool contact_forces);

  /// MuJoCo's message for the last fault or warning.
  const std::string& last_message() const { return last_message_; }

  /// Non-fatal warnings seen (contact or constraint buffers full, bad inertia).
  int64_t warnings() const { return warnings_; }

 private:
  const char* CheckAfter(bool call_ok);

  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  std::string name_;
  std::string last_message_;
  int64_t warnings_ = 0;
};

}  // namespace cher::envs::internal
