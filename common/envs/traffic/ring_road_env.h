#pragma once
/// @file
/// Ring Road (DESIGN.md §7): one controlled vehicle among 21 human drivers on a closed
/// single-lane ring, stepped in-process through libsumo. See docs/ENVIRONMENTS.md (traffic tasks).

#include <array>
#include <cstdint>
#include <iosfwd>
#include <span>
#include <string>
#include <vector>

#include "common/envs/env.h"
#include "common/envs/traffic/idm.h"
#include "common/envs/traffic/traffic_environment.h"

namespace cher::envs::traffic {

/// The Ring Road's settings; every field but the IDM can be set through EnvOptions.
struct RingRoadConfig {
  int human_vehicles = 21;      ///< IDM drivers (option "human_vehicles")
  double length_min_m = 220.0;  ///< ring length drawn uniformly at each reset ("length_min_m")
  double length_max_m = 270.0;  ///< ("length_max_m")
  double step_length_s = 0.2;   ///< simulation step
  /// Steps before the episode starts ("warmup_steps"): the paper's 1500. h-baselines warmed up
  /// 500 steps from randomly spaced vehicles; ours start evenly spaced, and need the paper's
  /// 1500 for its "regular and persistent" waves at the episode's start (docs/FIDELITY.md).
  int warmup_steps = 1500;
  int horizon = 1500;                ///< EnvOptions::horizon
  double max_accel_mps2 = 0.5;       ///< action bound
  double noise_std = 0.2;            ///< IDM acceleration noise σ, times √dt ("noise_std")
  bool controlled_as_human = false;  ///< drive the controlled vehicle by IDM and ignore actions
  /// h-baselines' ring-v0 of the paper's time (25 observations) subtracts the controlled
  /// vehicle's squared acceleration ("acceleration_penalty") and 5 while it moves at 1 m/s or
  /// less ("stopping_penalty") from the reward.
  bool acceleration_penalty = true;
  bool stopping_penalty = true;
  bool record_space_time = false;  ///< record every vehicle each step ("record_space_time")
  bool record_warmup = false;      ///< include the warm-up in the record ("record_warmup")
  int record_every_steps = 1;      ///< record every this many steps ("record_every_steps")
  bool sumo_verbose = false;       ///< let SUMO print instead of logging to a file
  IdmParams idm;                   ///< human drivers

  /// The defaults overridden by `options`. @throws cher::Error for an unknown or bad option.
  static RingRoadConfig FromOptions(const EnvOptions& options);
};

/// The Ring Road task.
///
/// Observation: the 5 most recent frames, newest first, of [own speed, leader speed, leader gap,
/// follower speed, follower gap] of the controlled vehicle (m/s and m, not normalised). Action:
/// its acceleration a in ±0.5 m/s². Reward 0.1·mean(v)² over all vehicles, less a² and less 5
/// while the controlled vehicle's speed is at most 1 m/s (h-baselines' penalties), and 0 in a
/// step the simulator faulted. The goal is the controlled vehicle's desired speed (index 0) in
/// [0, 10] m/s, absolute.
class RingRoadEnv final : public TrafficEnvironment {
 public:
  /// Number of values in one observation frame.
  static constexpr int kFrameSize = 5;
  /// Number of frames observed.
  static constexpr int kFrames = 5;

  /// Builds the task. @throws cher::Error for a bad option or when SUMO is not installed.
  explicit RingRoadEnv(const EnvOptions& options = {});

  /// The settings in force.
  const RingRoadConfig& config() const { return config_; }

  /// Every vehicle's current speed, index 0 the controlled vehicle, then its followers' order
  /// reversed (vehicle i+1 drives ahead of vehicle i).
  std::span<const double> speeds_mps() const { return speed_; }

 private:
  void LoadEpisode(uint64_t seed) override;
  const char* Simulate(std::span<const double> action) override;
  double Reward() const override;
  std::span<const double> road_speeds() const override { return speed_; }
  void FillInfo() override;
  void FillObservation(Observation* obs) const override;
  void DescribeFault(std::ostream& out) const override;

  // One simulation step with the controlled vehicle's acceleration `accel` (or IDM when
  // `as_human`); returns the fault that ended the episode, or nullptr.
  const char* Advance(double accel, bool as_human, bool count_events);
  void WriteFrame();

  RingRoadConfig config_;
  std::string netconvert_;
  std::string additional_path_;

  int n_ = 0;  // vehicles
  std::vector<std::string> ids_;
  std::vector<double> start_pos_m_;  // ring coordinate of each vehicle's front when inserted
  std::vector<double> pos_m_;
  std::vector<double> speed_;
  std::vector<double> command_;
  double speed_before_step_ = 0.0;  // the controlled vehicle's, for its commanded acceleration
  double length_m_ = 0.0;

  std::array<std::array<double, kFrameSize>, kFrames> frames_{};
  int newest_frame_ = 0;

  int64_t record_tick_ = 0;  // steps since the record started, for record_every_steps
};

}  // namespace cher::envs::traffic
