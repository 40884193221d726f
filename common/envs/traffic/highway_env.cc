#include "common/envs/traffic/highway_env.h"

#include <algorithm>
#include <cmath>

#include <libsumo/libsumo.h>

#include "common/util/check.h"

namespace cher::envs::traffic {

HighwayConfig HighwayConfig::FromOptions(const EnvOptions& options) {
  HighwayConfig c;
  internal::ParamReader params(options.params, "highway");
  c.inflow_veh_per_h = params.Get("inflow_veh_per_h", c.inflow_veh_per_h, 1.0, 5000.0);
  internal::ReadSharedOptions(options, params, c);
  return c;
}

namespace {

// a leader this far ahead stands for "no leader" in the IDM (free road)
constexpr double kFreeRoadGapM = 1.0e4;
// h-baselines' reward weight: 0.1·mean(v)²
constexpr double kSpeedRewardScale = 0.1;

// The highway's own info values (LayOutInfo): the outflow after the base's speed values, the
// rest after its event counters.
enum InfoIndex {
  kOutflow = TrafficEnvironment::kSpeedInfoCount,
  kVehicles = kOutflow + 1 + TrafficEnvironment::kEventInfoCount,
  kControlledInZone,
  kUnslottedSteps,
  kInfoCount,
};

}  // namespace

HighwayEnv::HighwayEnv(const EnvOptions& options)
    : TrafficEnvironment("highway"), config_(HighwayConfig::FromOptions(options)) {
  const int slots = config_.slots;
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
  // 0.1·mean(v)² at the road's top speed, or every slot's penalties: Σa² and stopping
  {
    const double top = config_.layout.highway_speed_mps;
    spec_.reward_bound = std::max(
        kSpeedRewardScale * top * top,
        slots * (config_.max_accel_mps2 * config_.max_accel_mps2 + internal::kStoppingPenalty));
  }
  LayOutInfo({"outflow_veh_per_h"},
             {"vehicles", "controlled_in_zone", "unslotted_controlled_steps"});
  CHER_DEMAND(static_cast<int>(info_.size()) == kInfoCount);

  const std::string netconvert = internal::FindSumoTool("netconvert");
  net_path_ = internal::HighwayNetwork(work_dir(), config_.layout, netconvert,
                                       work_dir() + "/netconvert.log");
  additional_path_ = internal::HighwayAdditional(work_dir());

  // every vehicle an episode can insert, named once so that stepping builds no strings
  headway_s_ = 3600.0 / config_.inflow_veh_per_h;
  const double episode_s =
      (config_.warmup_steps + config_.horizon * config_.sims_per_step + 2) * config_.step_length_s;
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
  frames_.assign(static_cast<size_t>(capacity_) * kSlotSize, 0.0);
}

void HighwayEnv::LoadEpisode(uint64_t seed) {
  std::vector<std::string> args =
      internal::CommonSumoArgs(config_.step_length_s, seed, log_path(), config_.sumo_verbose);
  // Flow's SumoParams(use_ballistic=True): positions advance by the mean of old and new speed
  args.insert(args.end(), {"--net-file", net_path_, "--additional-files", additional_path_,
                           "--step-method.ballistic", "true"});
  LoadSumo(args);

  // an empty road; vehicles arrive with the inflow during the warm-up
  first_ = departed_ = added_ = 0;
  std::fill(slot_of_.begin(), slot_of_.end(), -1);
  std::fill(slot_vehicle_.begin(), slot_vehicle_.end(), -1);
  std::fill(slot_accel_.begin(), slot_accel_.end(), 0.0);
  std::fill(frames_.begin(), frames_.end(), 0.0);
  slotted_ = 0;
  next_queued_ = 0;
  last_penalty_ = 0.0;
  next_insert_s_ = 0.0;
  time_s_ = libsumo::Simulation::getTime();
  step_speeds_.Clear();
  controlled_in_zone_ = 0;

  // the road holds at most one vehicle per (length + s0) metres
  const int most =
      static_cast<int>(road_length_m() / (internal::kVehicleLengthM + config_.idm.min_gap_m)) + 1;
  StartRecord(
      {config_.record_space_time, config_.record_warmup},
      static_cast<size_t>(most) * (static_cast<size_t>(config_.horizon) * config_.sims_per_step +
                                   (config_.record_warmup ? config_.warmup_steps : 0) + 1));
  // everyone drives as a human; the controlled vehicles' frames are taken every sims_per_step
  // SUMO steps, counted back from the warm-up's end, so the first observation has its history
  for (int w = 0; w < config_.warmup_steps && pending_fault_ == nullptr; ++w) {
    pending_fault_ = Advance({}, true, false);
    if ((config_.warmup_steps - 1 - w) % config_.sims_per_step == 0) PushFrames();
  }
  if (pending_fault_ == nullptr) UpdateSlots();
  episode_start_s_ = time_s_;
  episode_arrived_ = 0;
  unslotted_steps_ = 0;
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
  const double max_accel = config_.max_accel_mps2;
  double penalty = 0.0;
  try {
    // commands: the slot's action for slotted controlled vehicles, IDM plus noise otherwise
    for (int k = first_; k < departed_; ++k) {
      double a = 0.0;
      if (!as_human && slot_of_[k] >= 0) {
        a = accel[slot_of_[k]];
        // h-baselines' get_rl_accel: below max_accel·dt the action is shifted up so that every
        // action asks for a speed of at least 0 (the shifted value is the one penalised)
        if (speed_[k] < max_accel * dt) a += max_accel - speed_[k] / dt;
        penalty += a * a;
      } else {
        const bool has_leader = k > first_;
        const double gap_m =
            has_leader ? pos_m_[k - 1] - pos_m_[k] - internal::kVehicleLengthM : kFreeRoadGapM;
        const double leader_speed = has_leader ? speed_[k - 1] : speed_[k];
        // Flow's IDMController: v0 30 on every edge, noise σ·√dt, then the failsafe
        // obey_speed_limit caps the next speed at the limit of the vehicle's edge
        const double limit = SpeedLimit(pos_m_[k]);
        a = IdmAcceleration(config_.idm, speed_[k], leader_speed, gap_m,
                            config_.layout.highway_speed_mps) +
            noise_scale * noise_rng_.Normal();
        a = std::min(a, (limit - speed_[k]) / dt);
      }
      command_[k] = std::max(0.0, speed_[k] + a * dt);
      libsumo::Vehicle::setSpeed(ids_[k], command_[k]);
    }
    InsertDue();
    libsumo::Simulation::step();
    if (const char* fault = CountTeleportsAndCollisions()) return fault;

    // arrivals leave from the front, departures join at the back (single lane, FIFO)
    const int arrived = libsumo::Simulation::getArrivedNumber();
    const int departed = libsumo::Simulation::getDepartedNumber();
    // (a slotted vehicle cannot arrive before UpdateSlots frees its slot: the zone ends 500 m
    // before the road does)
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
        events_.CountSpeedChange(speed_[k], v, command_[k], dt);
      }
      speed_[k] = v;
      pos_m_[k] = start_pos_m_[k] + libsumo::Vehicle::getDistance(ids_[k]);
      step_speeds_.Add(v);
      if (count_events) episode_speeds_.Add(v);
      if (recording()) Record({time_s_, k, pos_m_[k], v, controlled_[k] != 0});
    }
  } catch (const std::exception& e) {
    return SumoErrorFault(e, departed_ - first_);
  }
  last_penalty_ = penalty;
  return nullptr;
}

void HighwayEnv::UpdateSlots() {
  // h-baselines' update_rl_veh: drop slotted vehicles past the zone (or gone), keeping the order
  int kept = 0;
  for (int s = 0; s < slotted_; ++s) {
    const int k = slot_vehicle_[s];
    if (k < first_ || pos_m_[k] > config_.zone_end_m) {
      slot_of_[k] = -1;
      continue;
    }
    slot_vehicle_[kept] = k;
    slot_of_[k] = kept;
    ++kept;
  }
  for (int s = kept; s < slotted_; ++s) slot_vehicle_[s] = -1;
  slotted_ = kept;
  // then take controlled vehicles in entry order (the road's order: front-most first) while a
  // slot is free; the queue waits while its head has not reached the zone, and a vehicle that
  // reaches the head past the zone is never controlled
  while (slotted_ < config_.slots) {
    while (next_queued_ < departed_ && !controlled_[next_queued_]) ++next_queued_;
    if (next_queued_ >= departed_) break;
    const int k = next_queued_;
    if (k >= first_ && pos_m_[k] < config_.zone_start_m) break;
    ++next_queued_;
    if (k < first_ || pos_m_[k] >= config_.zone_end_m) continue;
    slot_vehicle_[slotted_] = k;
    slot_of_[k] = slotted_;
    ++slotted_;
  }
  controlled_in_zone_ = 0;
  for (int k = first_; k < departed_; ++k) {
    if (controlled_[k] && pos_m_[k] >= config_.zone_start_m && pos_m_[k] <= config_.zone_end_m) {
      ++controlled_in_zone_;
    }
  }
}

void HighwayEnv::PushFrames() {
  // h-baselines' get_relative_obs: a missing neighbour reads the network's top speed and length
  const double none_speed =
      std::max(config_.layout.highway_speed_mps, config_.layout.slow_speed_mps);
  const double none_gap = road_length_m();
  for (int k = first_; k < departed_; ++k) {
    if (!controlled_[k]) continue;
    double* f = frames_.data() + static_cast<size_t>(k) * kSlotSize;
    std::copy_backward(f, f + kSlotSize - kFrameSize, f + kSlotSize);
    f[0] = speed_[k];
    const bool has_leader = k > first_;
    f[1] = has_leader ? speed_[k - 1] : none_speed;
    f[2] = has_leader ? pos_m_[k - 1] - pos_m_[k] - internal::kVehicleLengthM : none_gap;
    const bool has_follower = k + 1 < departed_;
    f[3] = has_follower ? speed_[k + 1] : none_speed;
    f[4] = has_follower ? pos_m_[k] - pos_m_[k + 1] - internal::kVehicleLengthM : none_gap;
  }
}

void HighwayEnv::FillObservation(Observation* obs) const {
  std::fill(obs->worker.begin(), obs->worker.end(), 0.0);
  for (int s = 0; s < slotted_; ++s) {
    const double* f = frames_.data() + static_cast<size_t>(slot_vehicle_[s]) * kSlotSize;
    std::copy(f, f + kSlotSize, obs->worker.begin() + s * kSlotSize);
  }
}

void HighwayEnv::FillInfo() {
  const double elapsed_s = time_s_ - episode_start_s_;
  FillSharedInfo();
  info_[kOutflow] =
      elapsed_s > 0.0 ? 3600.0 * static_cast<double>(episode_arrived_) / elapsed_s : 0.0;
  info_[kVehicles] = departed_ - first_;
  info_[kControlledInZone] = controlled_in_zone_;
  info_[kUnslottedSteps] = static_cast<double>(unslotted_steps_);
}

const char* HighwayEnv::Simulate(std::span<const double> action) {
  // keep only the occupied slots' actions (an empty slot's action is ignored: slots change only
  // between actions, so it reaches no vehicle)
  for (int s = 0; s < config_.slots; ++s) {
    slot_accel_[s] = s < slotted_ && !config_.controlled_as_human ? action[s] : 0.0;
  }
  // Flow's Env.step: the same action in each of the sims_per_step SUMO steps
  last_penalty_ = 0.0;
  const char* fault = nullptr;
  for (int sim = 0; sim < config_.sims_per_step && fault == nullptr; ++sim) {
    fault = Advance(slot_accel_, config_.controlled_as_human, true);
  }
  return fault;
}

double HighwayEnv::Reward() const {
  // h-baselines' AVOpenEnv.compute_reward over the vehicles with 500 <= x <= 2300 (0 with nobody
  // there): 0.1·mean(v)², minus Σa² of the slots' applied accelerations in the last SUMO step
  // (highway-v1), minus 5 per slot at <= 1 m/s if asked (highway-v0)
  double sum_v = 0.0;
  int in_zone = 0;
  for (int k = first_; k < departed_; ++k) {
    if (pos_m_[k] < config_.zone_start_m || pos_m_[k] > config_.zone_end_m) continue;
    sum_v += speed_[k];
    ++in_zone;
  }
  if (in_zone == 0) return 0.0;
  const double mean_v = sum_v / in_zone;
  double reward = kSpeedRewardScale * mean_v * mean_v;
  if (config_.acceleration_penalty) reward -= last_penalty_;
  if (config_.stopping_penalty) {
    for (int s = 0; s < slotted_; ++s) {
      if (speed_[slot_vehicle_[s]] <= internal::kStoppedSpeedMps) {
        reward -= internal::kStoppingPenalty;
      }
    }
  }
  return reward;
}

void HighwayEnv::AfterStep(bool faulted) {
  // the slots and frames move on from a sound state only
  if (!faulted) {
    UpdateSlots();
    PushFrames();
  }
  unslotted_steps_ += controlled_in_zone_ - slotted_;
}

}  // namespace cher::envs::traffic
