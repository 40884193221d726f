#include "common/envs/traffic/highway_env.h"

#include <algorithm>
#include <cmath>
#include <iostream>

#include <libsumo/libsumo.h>

#include "common/util/check.h"

namespace cher::envs::traffic {
namespace {

constexpr double kVehicleLengthM = 5.0;
// a leader this far ahead stands for "no leader" in the IDM (free road)
constexpr double kFreeRoadGapM = 1.0e4;

enum InfoIndex {
  kSuccess,
  kSpeedMean,
  kSpeedStd,
  kSpeedMin,
  kEpisodeSpeedMean,
  kEpisodeSpeedStd,
  kEpisodeSpeedMin,
  kOutflow,
  kCollisions,
  kEmergencyBrakes,
  kTeleports,
  kSafetyInterventions,
  kVehicles,
  kControlledInZone,
  kUnslottedSteps,
  kInfoCount,
};

const std::vector<std::string> kInfoNames = {"success",
                                             "speed_mean_mps",
                                             "speed_std_mps",
                                             "speed_min_mps",
                                             "episode_speed_mean_mps",
                                             "episode_speed_std_mps",
                                             "episode_speed_min_mps",
                                             "outflow_veh_per_h",
                                             "collisions",
                                             "emergency_brakes",
                                             "teleports",
                                             "safety_interventions",
                                             "vehicles",
                                             "controlled_in_zone",
                                             "unslotted_controlled_steps"};

}  // namespace

HighwayConfig HighwayConfig::FromOptions(const EnvOptions& options) {
  HighwayConfig c;
  internal::ParamReader params(options.params, "highway");
  c.inflow_veh_per_h = params.Get("inflow_veh_per_h", c.inflow_veh_per_h, 1.0, 5000.0);
  c.warmup_steps = params.GetInt("warmup_steps", c.warmup_steps, 0, 1000000);
  c.noise_std = params.Get("noise_std", c.noise_std, 0.0, 10.0);
  c.controlled_as_human = params.GetFlag("controlled_as_human", c.controlled_as_human);
  c.record_space_time = params.GetFlag("record_space_time", c.record_space_time);
  c.record_warmup = params.GetFlag("record_warmup", c.record_warmup);
  c.sumo_verbose = params.GetFlag("sumo_verbose", c.sumo_verbose);
  params.Finish();
  if (options.horizon) c.horizon = *options.horizon;
  CHER_THROW_UNLESS(c.horizon > 0, "highway horizon is ", c.horizon, ", expected > 0");
  return c;
}

HighwayEnv::HighwayEnv(const EnvOptions& options)
    : config_(HighwayConfig::FromOptions(options)), dir_("cher-highway-") {
  const int slots = config_.slots;
  spec_.name = "highway";
  spec_.obs_dim = slots * kSlotSize;
  spec_.context_dim = 0;
  spec_.action_low.assign(slots, -config_.max_accel_mps2);
  spec_.action_high.assign(slots, config_.max_accel_mps2);
  for (int s = 0; s < slots; ++s) spec_.goal_indices.push_back(s * kSlotSize);
  spec_.goal_low.assign(slots, 0.0);
  spec_.goal_high.assign(slots, 20.0);
  spec_.goal_mode = GoalMode::kAbsolute;
  spec_.horizon = config_.horizon;
  spec_.reward_scale = options.reward_scale.value_or(1.0);
  spec_.default_lambda = 0.01;
  spec_.info_names = kInfoNames;
  CHER_DEMAND(static_cast<int>(kInfoNames.size()) == kInfoCount);
  info_.assign(kInfoCount, 0.0);

  const std::string netconvert = internal::FindSumoTool("netconvert");
  log_path_ = dir_.path() + "/sumo.log";
  net_path_ = internal::HighwayNetwork(dir_.path(), config_.layout, netconvert,
                                       dir_.path() + "/netconvert.log");
  additional_path_ = internal::HighwayAdditional(dir_.path());

  // every vehicle an episode can insert, named once so that stepping builds no strings
  headway_s_ = 3600.0 / config_.inflow_veh_per_h;
  const double episode_s = (config_.warmup_steps + config_.horizon + 2) * config_.step_length_s;
  capacity_ = static_cast<int>(std::ceil(episode_s / headway_s_)) + 2;
  for (int k = 0; k < capacity_; ++k) {
    ids_.emplace_back("v");
    ids_.back() += std::to_string(k);
  }
  controlled_.assign(capacity_, 0);
  for (int k = 0; k < capacity_; ++k) {
    controlled_[k] = (k % config_.controlled_every) == config_.controlled_every - 1 ? 1 : 0;
  }
  start_pos_m_.assign(capacity_, 0.0);
  pos_m_.assign(capacity_, 0.0);
  speed_.assign(capacity_, 0.0);
  command_.assign(capacity_, 0.0);
  slot_of_.assign(capacity_, -1);
  slot_vehicle_.assign(slots, -1);
  slot_accel_.assign(slots, 0.0);
}

HighwayEnv::~HighwayEnv() {
  try {
    FinishEpisode();
  } catch (const std::exception& e) {
    std::cerr << "cher highway: " << e.what() << "\n";
  }
}

void HighwayEnv::Reset(uint64_t seed, Observation* obs) {
  FinishEpisode();
  episode_live_ = false;
  pending_fault_ = nullptr;
  noise_rng_ = Rng(seed, 1);

  std::vector<std::string> args =
      internal::CommonSumoArgs(config_.step_length_s, seed, log_path_, config_.sumo_verbose);
  args.insert(args.end(), {"--net-file", net_path_, "--additional-files", additional_path_});
  session_.Load(args);

  // an empty road; vehicles arrive with the inflow during the warm-up
  first_ = departed_ = added_ = 0;
  std::fill(slot_of_.begin(), slot_of_.end(), -1);
  std::fill(slot_vehicle_.begin(), slot_vehicle_.end(), -1);
  std::fill(slot_accel_.begin(), slot_accel_.end(), 0.0);
  next_insert_s_ = 0.0;
  time_s_ = libsumo::Simulation::getTime();
  events_ = {};
  step_speeds_.Clear();
  controlled_in_zone_ = 0;

  record_now_ = config_.record_space_time && config_.record_warmup;
  record_written_ = false;
  if (config_.record_space_time) {
    // the road holds at most one vehicle per (length + s0) metres
    const double road_m = config_.layout.highway_length_m + config_.layout.slow_length_m;
    const int most = static_cast<int>(road_m / (kVehicleLengthM + config_.idm.min_gap_m)) + 1;
    recorder_.Start(static_cast<size_t>(most) *
                    (config_.horizon + (config_.record_warmup ? config_.warmup_steps : 0) + 1));
  }
  for (int w = 0; w < config_.warmup_steps && pending_fault_ == nullptr; ++w) {
    pending_fault_ = Advance({}, true, false);
  }
  record_now_ = config_.record_space_time;
  episode_step_ = 0;
  episode_live_ = true;
  episode_start_s_ = time_s_;
  episode_arrived_ = 0;
  unslotted_steps_ = 0;
  episode_speeds_.Clear();
  for (int k = first_; k < departed_; ++k) episode_speeds_.Add(speed_[k]);
  FillInfo();
  FillObservation(obs);
}

void HighwayEnv::InsertDue() {
  while (next_insert_s_ <= time_s_ + 1e-9 && added_ < capacity_) {
    libsumo::Vehicle::add(ids_[added_], "r", controlled_[added_] ? "controlled" : "human", "now",
                          "0", "base", "24.1");
    ++added_;
    next_insert_s_ += headway_s_;
  }
}

const char* HighwayEnv::Advance(std::span<const double> accel, bool as_human, bool count_events) {
  const double dt = config_.step_length_s;
  const double noise_scale = config_.noise_std * std::sqrt(dt);
  try {
    // commands: the slot's action for slotted controlled vehicles, IDM plus noise otherwise
    for (int k = first_; k < departed_; ++k) {
      const bool has_leader = k > first_;
      const double gap_m = has_leader ? pos_m_[k - 1] - pos_m_[k] - kVehicleLengthM : kFreeRoadGapM;
      const double leader_speed = has_leader ? speed_[k - 1] : speed_[k];
      double a = 0.0;
      if (!as_human && slot_of_[k] >= 0) {
        a = accel[slot_of_[k]];
      } else {
        a = IdmAcceleration(config_.idm, speed_[k], leader_speed, gap_m, SpeedLimit(pos_m_[k])) +
            noise_scale * noise_rng_.Normal();
      }
      command_[k] = std::max(0.0, speed_[k] + a * dt);
      libsumo::Vehicle::setSpeed(ids_[k], command_[k]);
    }
    InsertDue();
    libsumo::Simulation::step();

    const int teleports = libsumo::Simulation::getStartingTeleportNumber();
    events_.teleports += teleports;
    if (teleports > 0) return "teleport";
    const int colliding = libsumo::Simulation::getCollidingVehiclesNumber();
    events_.collisions += colliding;
    if (colliding > 0) return "collision";

    // arrivals leave from the front, departures join at the back (single lane, FIFO)
    const int arrived = libsumo::Simulation::getArrivedNumber();
    const int departed = libsumo::Simulation::getDepartedNumber();
    for (int k = first_; k < first_ + arrived; ++k) {
      if (slot_of_[k] >= 0) slot_vehicle_[slot_of_[k]] = -1;
      slot_of_[k] = -1;
    }
    first_ += arrived;
    if (count_events) episode_arrived_ += arrived;
    const int new_from = departed_;
    departed_ += departed;
    if (departed_ > added_ || libsumo::Vehicle::getIDCount() != departed_ - first_) {
      return "vehicle_lost";
    }
    time_s_ = libsumo::Simulation::getTime();
    step_speeds_.Clear();
    for (int k = first_; k < departed_; ++k) {
      const double v = libsumo::Vehicle::getSpeed(ids_[k]);
      if (k >= new_from) {
        // a vehicle just inserted: its front, and SUMO's checks on every later command
        start_pos_m_[k] = libsumo::Vehicle::getLanePosition(ids_[k]);
        libsumo::Vehicle::setSpeedMode(ids_[k], internal::kSpeedModeAllChecks);
      } else if (count_events) {
        if ((speed_[k] - v) / dt > internal::kEmergencyDecelMps2) ++events_.emergency_brakes;
        if (std::abs(v - command_[k]) > internal::kInterventionToleranceMps) {
          ++events_.safety_interventions;
        }
      }
      speed_[k] = v;
      pos_m_[k] = start_pos_m_[k] + libsumo::Vehicle::getDistance(ids_[k]);
      step_speeds_.Add(v);
      if (count_events) episode_speeds_.Add(v);
      if (record_now_) recorder_.Add({time_s_, k, pos_m_[k], v, controlled_[k] != 0});
    }
  } catch (const std::exception& e) {
    std::cerr << "cher highway: SUMO error at t=" << time_s_ << " s: " << e.what() << "\n";
    // a vehicle that vanished makes the next call on it fail: name that, not the symptom
    const bool lost =
        libsumo::Simulation::isLoaded() && libsumo::Vehicle::getIDCount() != departed_ - first_;
    return lost ? "vehicle_lost" : "simulator_error";
  }
  UpdateSlots();
  return nullptr;
}

void HighwayEnv::UpdateSlots() {
  // free the slots of vehicles that left the zone, then fill free slots front-most first
  for (int s = 0; s < config_.slots; ++s) {
    const int k = slot_vehicle_[s];
    if (k >= 0 && pos_m_[k] >= config_.zone_end_m) {
      slot_vehicle_[s] = -1;
      slot_of_[k] = -1;
    }
  }
  controlled_in_zone_ = 0;
  int next_free = 0;
  for (int k = first_; k < departed_; ++k) {
    if (!controlled_[k] || pos_m_[k] < config_.zone_start_m || pos_m_[k] >= config_.zone_end_m) {
      continue;
    }
    ++controlled_in_zone_;
    if (slot_of_[k] >= 0) continue;
    while (next_free < config_.slots && slot_vehicle_[next_free] >= 0) ++next_free;
    if (next_free == config_.slots) continue;
    slot_vehicle_[next_free] = k;
    slot_of_[k] = next_free;
  }
}

void HighwayEnv::FillObservation(Observation* obs) const {
  CHER_THROW_UNLESS(obs != nullptr && static_cast<int>(obs->worker.size()) == spec_.obs_dim,
                    "highway observation must hold ", spec_.obs_dim, " worker values, got ",
                    obs == nullptr ? 0 : obs->worker.size());
  std::fill(obs->worker.begin(), obs->worker.end(), 0.0);
  for (int s = 0; s < config_.slots; ++s) {
    const int k = slot_vehicle_[s];
    if (k < 0) continue;
    double* out = obs->worker.data() + s * kSlotSize;
    out[0] = speed_[k];
    if (k > first_) {
      out[1] = speed_[k - 1];
      out[2] = pos_m_[k - 1] - pos_m_[k] - kVehicleLengthM;
    }
    if (k + 1 < departed_) {
      out[3] = speed_[k + 1];
      out[4] = pos_m_[k] - pos_m_[k + 1] - kVehicleLengthM;
    }
  }
}

void HighwayEnv::FillInfo() {
  const bool faulted = events_.collisions > 0 || events_.teleports > 0 || pending_fault_ != nullptr;
  const double elapsed_s = time_s_ - episode_start_s_;
  info_[kSuccess] = faulted ? 0.0 : 1.0;
  info_[kSpeedMean] = step_speeds_.mean();
  info_[kSpeedStd] = step_speeds_.stddev();
  info_[kSpeedMin] = step_speeds_.minimum();
  info_[kEpisodeSpeedMean] = episode_speeds_.mean();
  info_[kEpisodeSpeedStd] = episode_speeds_.stddev();
  info_[kEpisodeSpeedMin] = episode_speeds_.minimum();
  info_[kOutflow] =
      elapsed_s > 0.0 ? 3600.0 * static_cast<double>(episode_arrived_) / elapsed_s : 0.0;
  info_[kCollisions] = static_cast<double>(events_.collisions);
  info_[kEmergencyBrakes] = static_cast<double>(events_.emergency_brakes);
  info_[kTeleports] = static_cast<double>(events_.teleports);
  info_[kSafetyInterventions] = static_cast<double>(events_.safety_interventions);
  info_[kVehicles] = departed_ - first_;
  info_[kControlledInZone] = controlled_in_zone_;
  info_[kUnslottedSteps] = static_cast<double>(unslotted_steps_);
}

StepOutcome HighwayEnv::Step(std::span<const double> action, Observation* obs) {
  CHER_THROW_UNLESS(static_cast<int>(action.size()) == config_.slots, "highway action has ",
                    action.size(), " values, expected ", config_.slots);
  for (double a : action) {
    CHER_THROW_UNLESS(std::isfinite(a), "highway action value ", a, " is not finite");
  }
  CHER_THROW_UNLESS(episode_live_, "highway Step without a live episode: call Reset first");
  CHER_THROW_UNLESS(session_.owns(),
                    "another traffic environment in this process took over libsumo (one "
                    "simulation per process); call Reset before stepping this one");
  // clip, and keep only the occupied slots' actions (an empty slot's action is ignored)
  double penalty = 0.0;
  for (int s = 0; s < config_.slots; ++s) {
    double a = action[s];
    if (a < spec_.action_low[s] || a > spec_.action_high[s]) {
      ++clipped_actions_;
      a = std::clamp(a, spec_.action_low[s], spec_.action_high[s]);
    }
    slot_accel_[s] = slot_vehicle_[s] >= 0 && !config_.controlled_as_human ? a : 0.0;
    penalty += slot_accel_[s] * slot_accel_[s];
  }

  StepOutcome out;
  const char* fault = pending_fault_;
  if (fault == nullptr) fault = Advance(slot_accel_, config_.controlled_as_human, true);
  ++episode_step_;
  if (fault != nullptr) {
    pending_fault_ = fault;
    ++simulator_faults_;
    out.truncated = true;
    out.truncation_reason = fault;
    std::cerr << "cher highway: episode truncated (" << fault << ") at step " << episode_step_
              << ", t=" << time_s_ << " s; SUMO log " << log_path_ << "\n";
  } else if (episode_step_ >= spec_.horizon) {
    out.truncated = true;
    out.truncation_reason = "horizon";
  }

  // reward over the vehicles in the control zone
  double sq = 0.0;
  int in_zone = 0;
  for (int k = first_; k < departed_; ++k) {
    if (pos_m_[k] < config_.zone_start_m || pos_m_[k] >= config_.zone_end_m) continue;
    const double d = speed_[k] - config_.target_speed_mps;
    sq += d * d;
    ++in_zone;
  }
  const double best = config_.target_speed_mps * std::sqrt(static_cast<double>(in_zone));
  out.reward = 0.1 * std::max(best - std::sqrt(sq), 0.0) - penalty;
  int slotted = 0;
  for (int s = 0; s < config_.slots; ++s) slotted += slot_vehicle_[s] >= 0 ? 1 : 0;
  unslotted_steps_ += controlled_in_zone_ - slotted;

  FillInfo();
  FillObservation(obs);
  if (out.truncated || out.done) {
    episode_live_ = false;
    FinishEpisode();
  }
  return out;
}

void HighwayEnv::FinishEpisode() {
  if (config_.record_space_time && !record_written_ && !space_time_path_.empty() &&
      !recorder_.samples().empty()) {
    record_written_ = true;
    recorder_.WriteCsv(space_time_path_);
  }
}

void HighwayEnv::SetEvalTarget(int index) {
  CHER_THROW_UNLESS(index == -1, "highway has no evaluation targets; index ", index,
                    " is out of range (only -1, the training distribution)");
}

}  // namespace cher::envs::traffic
