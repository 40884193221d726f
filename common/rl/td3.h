#pragma once
/// @file
/// TD3 for one level of the hierarchy (or flat): an actor, twin critics with min target, target
/// policy smoothing, delayed actor and target updates, Huber critic loss and Polyak targets.

#include <chrono>
#include <optional>
#include <vector>

#include "common/nn/adam.h"
#include "common/nn/mlp.h"
#include "common/nn/threads.h"
#include "common/rl/config.h"
#include "common/rl/schedule_tuner.h"
#include "common/util/binary_io.h"
#include "common/util/rng.h"

namespace cher::rl {

/// What one critic update measured.
struct CriticStats {
  double loss = 0.0;    ///< Huber loss of critic 1 plus that of critic 2 (batch means)
  double q_mean = 0.0;  ///< mean of critic 1 on the batch
};

/// Huber loss of residual x with threshold d, and its derivative.
inline float Huber(float x, float d) {
  const float a = x < 0 ? -x : x;
  return a <= d ? 0.5f * x * x : d * (a - 0.5f * d);
}
inline float HuberGrad(float x, float d) { return x > d ? d : (x < -d ? -d : x); }

/// One TD3 agent. The actor maps a state to an action in [low, high]; each critic maps
/// [state; action] to a value.
class Td3 {
 public:
  /// Builds and initialises (the authors' initialisation) every network; targets start equal.
  /// With `conv`, the state begins with an image and every network (actor, critics, targets)
  /// has its own encoder in front, as h-baselines builds them; state_dim counts the image.
  /// Every network runs its batched passes at config.precision.
  /// @throws cher::Error where that precision cannot run (nn::CheckPrecisionAvailable).
  Td3(const std::string& name, int state_dim, std::vector<float> action_low,
      std::vector<float> action_high, const Td3Config& config, Rng& init_rng,
      const std::optional<nn::ConvShape>& conv = std::nullopt);

  /// One update of both critics towards y = r + γ·not_done·min(Q1', Q2')(s', π'(s') + ε), with
  /// ε the clipped target policy noise. @throws cher::Error on a non-finite gradient.
  CriticStats UpdateCritics(const nn::Matrix& state, const nn::Matrix& action,
                            const nn::Matrix& reward, const nn::Matrix& next_state,
                            const nn::Matrix& not_done, Rng& rng);

  /// One actor step on L = −mean Q1(s, π(s)); returns L. @throws cher::Error on a non-finite
  /// gradient.
  double UpdateActor(const nn::Matrix& state);

  /// Applies `grad_action` (dL/dπ(s), action_dim × B, for the last actor Forward) to the actor's
  /// parameters with one Adam step.
  void StepActor(const nn::Matrix& grad_action);

  /// One Adam step on the actor with the gradients already in actor().grads().
  /// @throws cher::Error on a non-finite gradient.
  void ApplyActorGrads();

  /// Polyak-averages every target towards its network.
  void UpdateTargets();

  /// The TD target for a batch (exposed for tests): 1 × B.
  const nn::Matrix& TargetValues(const nn::Matrix& reward, const nn::Matrix& next_state,
                                 const nn::Matrix& not_done, Rng& rng);

  nn::Mlp& actor() { return actor_; }
  const nn::Mlp& actor() const { return actor_; }
  nn::Mlp& critic1() { return critic1_; }
  nn::Mlp& critic2() { return critic2_; }
  const nn::Mlp& critic1() const { return critic1_; }
  const nn::Mlp& critic2() const { return critic2_; }
  nn::Mlp& actor_target() { return actor_target_; }
  nn::Mlp& critic1_target() { return critic1_target_; }
  nn::Mlp& critic2_target() { return critic2_target_; }
  int state_dim() const { return state_dim_; }
  int action_dim() const { return static_cast<int>(low_.size()); }
  const std::vector<float>& action_low() const { return low_; }
  const std::vector<float>& action_high() const { return high_; }
  const Td3Config& config() const { return config_; }

  /// With two or more nn threads, each update (UpdateCritics and the actor step and target
  /// averages after it) runs under a schedule: the one ScheduleTuner finds fastest on this
  /// machine, timed as the updates go, or the one forced here (nullopt: back to timing). Every
  /// schedule gives the same bits.
  void ForceSchedule(std::optional<UpdateSchedule> schedule) {
    forced_schedule_ = schedule;
    if (schedule) schedule_ = *schedule;  // from the next call on, an actor step's included
  }
  /// The schedule of the last update begun, and the tuner behind it.
  UpdateSchedule schedule() const { return schedule_; }
  const ScheduleTuner& tuner() const { return tuner_; }

  /// Writes / restores every network, target and optimizer moment.
  void Save(BinaryWriter& out) const;
  void Load(BinaryReader& in);

 private:
  // Adds the wall time of an update's call to update_seconds_ (with two or more threads and no
  // forced schedule); the one that starts an update first records the last update's time with
  // the tuner and picks this one's schedule. Under the one-thread schedule the call runs on the
  // caller alone.
  class StepClock {
   public:
    StepClock(Td3* td3, bool starts_update);
    ~StepClock();

   private:
    Td3* td3_;
    std::chrono::steady_clock::time_point start_;
    std::optional<nn::ScopedOneThread> one_thread_;  // under the one-thread schedule
  };
  // the kOwned schedule's values: critic 1's and 2's of the batch, both targets'
  void OwnedValues(const nn::Matrix& next_state, Rng& rng);
  // the smoothed target actions for next_state, and next_critic_in_ = (next_state, them)
  void TargetActions(const nn::Matrix& next_state, Rng& rng);
  // target_ from the target critics' last outputs (on next_critic_in_)
  void TargetFromTwins(const nn::Matrix& reward, const nn::Matrix& not_done);
  // UpdateActor with the actor and critic 1 on two threads, each piece of the batch passed along
  double UpdateActorPipelined(const nn::Matrix& state);
  void CheckFinite(const nn::Mlp& net, const char* which) const;
  void Concat(const nn::Matrix& top, const nn::Matrix& bottom, nn::Matrix* out) const;

  std::string name_;
  int state_dim_;
  std::vector<float> low_, high_;
  Td3Config config_;
  nn::Mlp actor_, critic1_, critic2_;
  nn::Mlp actor_target_, critic1_target_, critic2_target_;
  nn::Adam actor_opt_, critic1_opt_, critic2_opt_;
  // workspaces, kept alive between updates
  nn::Matrix next_action_, critic_in_, next_critic_in_, target_, grad_q_;
  // whether the actor's last Adam step ran whole on the caller (the pipelined step), where its
  // Polyak average then runs too
  bool actor_on_caller_ = false;
  UpdateSchedule schedule_ = UpdateSchedule::kSplit;
  std::optional<UpdateSchedule> forced_schedule_;
  ScheduleTuner tuner_;
  double update_seconds_ = 0;    // the current update's time so far
  nn::Matrix critic_grad_q_[2];  // each twin critic's loss gradient, apart so they run side by side
};

/// Writes / restores an Mlp's parameters and an Adam's state (shared with other levels).
void SaveNet(const nn::Mlp& net, BinaryWriter& out);
void LoadNet(nn::Mlp* net, BinaryReader& in);
void SaveAdam(const nn::Adam& opt, BinaryWriter& out);
void LoadAdam(nn::Adam* opt, BinaryReader& in);

}  // namespace cher::rl
