#pragma once
/// @file
/// Highway (DESIGN.md §7): an open single-lane road with inflow, a slow downstream stretch that
/// seeds stop-and-go waves, and 1 in 12 vehicles controlled by one centralised policy through a
/// fixed number of slots. See docs/ENVIRONMENTS.md (traffic tasks).

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "common/envs/env.h"
#include "common/envs/traffic/idm.h"
#include "common/envs/traffic/traffic_environment.h"
#include "common/envs/traffic/traffic_networks.h"

namespace cher::envs::traffic {

/// The Highway's settings; the named ones can be set through EnvOptions::params. The defaults are
/// h-baselines' "highway-v1" at commit 6d241a2 (2020-12-26), the code of the paper's era; see
/// docs/ENVIRONMENTS.md and docs/FIDELITY.md for each value's source.
struct HighwayConfig {
  internal::HighwayLayout layout;    ///< 2500 m at 30 m/s, then 300 m at 6 m/s
  double inflow_veh_per_h = 2215.0;  ///< ("inflow_veh_per_h")
  double entry_speed_mps = 24.1;
  int controlled_every = 12;    ///< every 12th inserted vehicle is controlled (penetration 1/12)
  double zone_start_m = 500.0;  ///< control zone
  double zone_end_m = 2300.0;
  int slots = 10;              ///< controlled slots of the centralised policy
  double step_length_s = 0.4;  ///< one SUMO step
  int sims_per_step = 3;       ///< SUMO steps per action (1.2 s)
  int warmup_steps = 1500;     ///< SUMO steps (not actions) before the episode ("warmup_steps")
  int horizon = 1500;          ///< actions per episode, EnvOptions::horizon
  double max_accel_mps2 = 0.5;
  bool acceleration_penalty = true;  ///< subtract Σa² of the slots ("acceleration_penalty")
  bool stopping_penalty = false;     ///< subtract 5 per slot at ≤ 1 m/s ("stopping_penalty")
  double noise_std = 0.3;            ///< IDM acceleration noise σ, times √dt ("noise_std")
  bool controlled_as_human = false;  ///< ("controlled_as_human")
  bool record_space_time = false;    ///< ("record_space_time")
  bool record_warmup = false;        ///< ("record_warmup")
  bool sumo_verbose = false;         ///< ("sumo_verbose")
  IdmParams idm;

  /// The defaults overridden by `options`. @throws cher::Error for an unknown or bad option.
  static HighwayConfig FromOptions(const EnvOptions& options);
};

/// The Highway task.
///
/// One Step applies the action, then advances SUMO `sims_per_step` (3) steps of 0.4 s, applying
/// the same per-slot accelerations and recomputing the humans' IDM in each; the observation and
/// the reward are taken once, after the last of them (Flow's Env.step, h-baselines' AVOpenEnv).
///
/// Slots (h-baselines' update_rl_veh): after every action, a slot whose vehicle has passed the
/// control zone's end is freed and the later slots move up one; then the controlled vehicles that
/// entered the zone, front-most first, fill the free slots at the end. Occupied slots are thus a
/// prefix, in road order (slot 0 is the front-most). A controlled vehicle without a slot, or
/// outside the zone, drives as a human.
///
/// Observation: per slot, 5 frames newest first (one per action, of that slot's vehicle, zeros
/// before it existed) of [own speed, leader speed, leader gap, follower speed, follower gap], raw
/// m/s and m; a missing neighbour reads the road's top speed (30 m/s) and its length (2800 m);
/// an empty slot reads zeros. Action: per slot an acceleration in ±0.5 m/s² (ignored for an
/// empty slot). Goals: per slot the desired speed (the newest own-speed entries, indices 25·i) in
/// [0, 20] m/s, absolute. Reward, over the vehicles with 500 ≤ x ≤ 2300 m: 0.1·mean(v)² − Σa²
/// over the occupied slots' applied accelerations of the last SUMO step (0 with no vehicle there
/// or after a fault; "stopping_penalty" adds −5 per slot at ≤ 1 m/s). Humans: IDM (v0 30) plus
/// noise σ·√dt, the next speed capped at the limit of the vehicle's edge (Flow's failsafe
/// obey_speed_limit); SUMO's checks stay on and it updates positions ballistically (as Flow did).
class HighwayEnv final : public TrafficEnvironment {
 public:
  /// Values of one frame: own speed, leader speed, leader gap, follower speed, follower gap.
  static constexpr int kFrameSize = 5;
  /// Frames per slot, newest first.
  static constexpr int kFrames = 5;
  /// Values observed per slot.
  static constexpr int kSlotSize = kFrames * kFrameSize;

  /// Builds the task. @throws cher::Error for a bad option or when SUMO is not installed.
  explicit HighwayEnv(const EnvOptions& options = {});

  /// The settings in force.
  const HighwayConfig& config() const { return config_; }

  /// The vehicle (insertion index) in each slot, -1 for an empty slot (empty slots follow the
  /// occupied ones).
  std::span<const int> slot_vehicles() const { return slot_vehicle_; }

  /// SUMO's clock, s.
  double sim_time_s() const { return time_s_; }

  /// Vehicles inserted into SUMO and not yet arrived.
  int active_vehicles() const { return departed_ - first_; }

 private:
  void LoadEpisode(uint64_t seed) override;
  const char* Simulate(std::span<const double> action) override;
  double Reward() const override;
  void AfterStep(bool faulted) override;
  std::span<const double> road_speeds() const override {
    return std::span<const double>(speed_).subspan(first_, departed_ - first_);
  }
  void FillInfo() override;
  void FillObservation(Observation* obs) const override;

  // One SUMO step: the slotted vehicles take `accel` (unless `as_human`), the rest drive by IDM;
  // returns the fault that ended the episode, or nullptr.
  const char* Advance(std::span<const double> accel, bool as_human, bool count_events);
  void InsertDue();
  void UpdateSlots();
  void PushFrames();
  double road_length_m() const {
    return config_.layout.highway_length_m + config_.layout.slow_length_m;
  }
  double SpeedLimit(double pos_m) const {
    return pos_m < config_.layout.highway_length_m ? config_.layout.highway_speed_mps
                                                   : config_.layout.slow_speed_mps;
  }

  HighwayConfig config_;
  std::string net_path_;
  std::string additional_path_;
  double headway_s_ = 0.0;

  // vehicles by insertion index; [first_, departed_) are on the road, [departed_, added_)
  // wait for insertion; single lane and no teleports keep this order the road's order
  int capacity_ = 0;
  std::vector<std::string> ids_;
  std::vector<uint8_t> controlled_;
  std::vector<double> start_pos_m_;
  std::vector<double> pos_m_;
  std::vector<double> speed_;
  std::vector<double> command_;
  std::vector<int> slot_of_;
  std::vector<int> slot_vehicle_;
  std::vector<double> slot_accel_;
  std::vector<double> frames_;  // kSlotSize per vehicle, newest frame first
  int slotted_ = 0;             // occupied slots, a prefix of slot_vehicle_
  int next_queued_ = 0;         // the first vehicle not yet considered for a slot
  double last_penalty_ = 0.0;   // Σa² of the slotted vehicles in the last SUMO step
  int first_ = 0;
  int departed_ = 0;
  int added_ = 0;
  double next_insert_s_ = 0.0;

  double episode_start_s_ = 0.0;
  int64_t episode_arrived_ = 0;
  int controlled_in_zone_ = 0;
  int64_t unslotted_steps_ = 0;
};

}  // namespace cher::envs::traffic
