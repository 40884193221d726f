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
#include "common/envs/traffic/space_time_recorder.h"
#include "common/envs/traffic/sumo_session.h"
#include "common/envs/traffic/traffic_common.h"
#include "common/envs/traffic/traffic_networks.h"
#include "common/util/rng.h"

namespace cher::envs::traffic {

/// The Highway's settings; the named ones can be set through EnvOptions::params.
struct HighwayConfig {
  internal::HighwayLayout layout;    ///< 2500 m at 30 m/s, then 500 m at 6 m/s
  double inflow_veh_per_h = 2215.0;  ///< ("inflow_veh_per_h")
  double entry_speed_mps = 24.1;
  int controlled_every = 12;    ///< every 12th inserted vehicle is controlled
  double zone_start_m = 500.0;  ///< control zone
  double zone_end_m = 2300.0;
  int slots = 10;  ///< controlled slots of the centralised policy
  double step_length_s = 0.4;
  int warmup_steps = 1500;  ///< ("warmup_steps")
  int horizon = 1500;       ///< EnvOptions::horizon
  double max_accel_mps2 = 0.5;
  double target_speed_mps = 10.0;    ///< the reward's desired speed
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
/// Slots: a controlled vehicle takes the lowest free slot when it is inside the control zone
/// (front-most vehicles first) and keeps it until it leaves the zone; then the slot is free.
/// A controlled vehicle in the zone without a free slot, and every controlled vehicle outside
/// the zone, drives as a human. Observation: per slot [own speed, leader speed, leader gap,
/// follower speed, follower gap] (zeros for an empty slot or a missing neighbour); action: per
/// slot an acceleration in ±0.5 m/s² (ignored for an empty slot); goals: per slot the desired
/// speed (the own-speed entries) in [0, 20] m/s, absolute. Reward 0.1·max(‖10·1‖ − ‖v − 10·1‖, 0)
/// − Σa² over the vehicles in the control zone and the occupied slots' actions.
class HighwayEnv final : public Environment {
 public:
  /// Values observed per slot.
  static constexpr int kSlotSize = 5;

  /// Builds the task. @throws cher::Error for a bad option or when SUMO is not installed.
  explicit HighwayEnv(const EnvOptions& options = {});
  ~HighwayEnv() override;

  const EnvSpec& spec() const override { return spec_; }
  void Reset(uint64_t seed, Observation* obs) override;
  StepOutcome Step(std::span<const double> action, Observation* obs) override;
  std::span<const double> info() const override { return info_; }
  void SetEvalTarget(int index) override;
  int64_t clipped_actions() const override { return clipped_actions_; }
  int64_t simulator_faults() const override { return simulator_faults_; }

  /// Writes each episode's space-time record to `path` when it ends (option
  /// "record_space_time" = 1).
  void SetSpaceTimePath(std::string path) { space_time_path_ = std::move(path); }

  /// The current episode's space-time record.
  const std::vector<SpaceTimeSample>& space_time() const { return recorder_.samples(); }

  /// The settings in force.
  const HighwayConfig& config() const { return config_; }

  /// The vehicle (insertion index) in each slot, -1 for an empty slot.
  std::span<const int> slot_vehicles() const { return slot_vehicle_; }

  /// Vehicles inserted into SUMO and not yet arrived.
  int active_vehicles() const { return departed_ - first_; }

 private:
  const char* Advance(std::span<const double> accel, bool as_human, bool count_events);
  void InsertDue();
  void UpdateSlots();
  void FillObservation(Observation* obs) const;
  void FillInfo();
  void FinishEpisode();
  double SpeedLimit(double pos_m) const {
    return pos_m < config_.layout.highway_length_m ? config_.layout.highway_speed_mps
                                                   : config_.layout.slow_speed_mps;
  }

  HighwayConfig config_;
  EnvSpec spec_;
  internal::TempDir dir_;
  internal::SumoSession session_;
  std::string net_path_;
  std::string additional_path_;
  std::string log_path_;
  std::string space_time_path_;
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
  int first_ = 0;
  int departed_ = 0;
  int added_ = 0;
  double next_insert_s_ = 0.0;
  double time_s_ = 0.0;
  Rng noise_rng_;

  int episode_step_ = 0;
  bool episode_live_ = false;
  const char* pending_fault_ = nullptr;
  double episode_start_s_ = 0.0;
  int64_t episode_arrived_ = 0;
  int controlled_in_zone_ = 0;
  int64_t unslotted_steps_ = 0;
  internal::SpeedStats step_speeds_;
  internal::SpeedStats episode_speeds_;
  internal::EventCounters events_;
  std::vector<double> info_;
  SpaceTimeRecorder recorder_;
  bool record_now_ = false;
  bool record_written_ = false;

  int64_t clipped_actions_ = 0;
  int64_t simulator_faults_ = 0;
};

}  // namespace cher::envs::traffic
