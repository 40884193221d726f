#include "common/envs/traffic/ring_road_env.h"

#include <algorithm>
#include <cmath>
#include <iostream>

#include <libsumo/libsumo.h>

#include "common/envs/traffic/traffic_networks.h"
#include "common/util/check.h"

namespace cher::envs::traffic {
namespace {

constexpr double kVehicleLengthM = 5.0;
constexpr double kRoadSpeedLimitMps = 30.0;
// h-baselines' stopping penalty: 5 for a controlled vehicle at 1 m/s or less
constexpr double kStoppedSpeedMps = 1.0;
constexpr double kStoppingPenalty = 5.0;

// Info layout; the order is the one of kInfoNames.
enum InfoIndex {
  kSuccess,
  kSpeedMean,
  kSpeedStd,
  kSpeedMin,
  kEpisodeSpeedMean,
  kEpisodeSpeedStd,
  kEpisodeSpeedMin,
  kCollisions,
  kEmergencyBrakes,
  kTeleports,
  kSafetyInterventions,
  kVehicles,
  kRingLength,
  kInfoCount,
};

const std::vector<std::string> kInfoNames = {"success",
                                             "speed_mean_mps",
                                             "speed_std_mps",
                                             "speed_min_mps",
                                             "episode_speed_mean_mps",
                                             "episode_speed_std_mps",
                                             "episode_speed_min_mps",
                                             "collisions",
                                             "emergency_brakes",
                                             "teleports",
                                             "safety_interventions",
                                             "vehicles",
                                             "ring_length_m"};

}  // namespace

RingRoadConfig RingRoadConfig::FromOptions(const EnvOptions& options) {
  RingRoadConfig c;
  internal::ParamReader params(options.params, "ring");
  c.human_vehicles = params.GetInt("human_vehicles", c.human_vehicles, 1, 200);
  c.length_min_m = params.Get("length_min_m", c.length_min_m, 50.0, 5000.0);
  c.length_max_m = params.Get("length_max_m", c.length_max_m, c.length_min_m, 5000.0);
  c.warmup_steps = params.GetInt("warmup_steps", c.warmup_steps, 0, 1000000);
  c.noise_std = params.Get("noise_std", c.noise_std, 0.0, 10.0);
  c.controlled_as_human = params.GetFlag("controlled_as_human", c.controlled_as_human);
  c.acceleration_penalty = params.GetFlag("acceleration_penalty", c.acceleration_penalty);
  c.stopping_penalty = params.GetFlag("stopping_penalty", c.stopping_penalty);
  c.record_space_time = params.GetFlag("record_space_time", c.record_space_time);
  c.record_warmup = params.GetFlag("record_warmup", c.record_warmup);
  c.record_every_steps = params.GetInt("record_every_steps", c.record_every_steps, 1, 100000);
  c.sumo_verbose = params.GetFlag("sumo_verbose", c.sumo_verbose);
  params.Finish();
  if (options.horizon) c.horizon = *options.horizon;
  CHER_THROW_UNLESS(c.horizon > 0, "ring horizon is ", c.horizon, ", expected > 0");
  const double spacing_m = c.length_min_m / (c.human_vehicles + 1);
  CHER_THROW_UNLESS(spacing_m > kVehicleLengthM + 0.5, "ring of ", c.length_min_m,
                    " m cannot hold ", c.human_vehicles + 1, " vehicles of ", kVehicleLengthM,
                    " m");
  return c;
}

RingRoadEnv::RingRoadEnv(const EnvOptions& options)
    : config_(RingRoadConfig::FromOptions(options)), dir_("cher-ring-") {
  spec_.name = "ring";
  spec_.obs_dim = kFrames * kFrameSize;
  spec_.context_dim = 0;
  spec_.action_low = {-config_.max_accel_mps2};
  spec_.action_high = {config_.max_accel_mps2};
  spec_.goal_indices = {0};
  spec_.goal_low = {0.0};
  spec_.goal_high = {10.0};
  spec_.goal_mode = GoalMode::kAbsolute;
  spec_.horizon = config_.horizon;
  spec_.reward_scale = options.reward_scale.value_or(1.0);
  spec_.default_lambda = 0.01;
  // 0.1·mean(v)², no vehicle faster than the road's limit
  spec_.reward_bound = 0.1 * kRoadSpeedLimitMps * kRoadSpeedLimitMps;
  spec_.info_names = kInfoNames;
  // scored by return and speeds; "success" only marks an episode without a simulator fault
  spec_.has_success = false;
  spec_.eval_extras = {"episode_speed_mean_mps", "episode_speed_std_mps", "safety_interventions"};
  CHER_DEMAND(static_cast<int>(kInfoNames.size()) == kInfoCount);
  info_.assign(kInfoCount, 0.0);

  netconvert_ = internal::FindSumoTool("netconvert");
  log_path_ = dir_.path() + "/sumo.log";
  additional_path_ = internal::RingAdditional(dir_.path());

  n_ = config_.human_vehicles + 1;
  for (int i = 0; i < n_; ++i) {
    ids_.emplace_back(i == 0 ? "c" : "h");
    ids_.back() += std::to_string(i);
  }
  start_pos_m_.assign(n_, 0.0);
  pos_m_.assign(n_, 0.0);
  speed_.assign(n_, 0.0);
  command_.assign(n_, 0.0);
}

RingRoadEnv::~RingRoadEnv() {
  try {
    FinishEpisode();
  } catch (const std::exception& e) {
    std::cerr << "cher ring: " << e.what() << "\n";
  }
}

void RingRoadEnv::Reset(uint64_t seed, Observation* obs) {
  FinishEpisode();
  episode_live_ = false;
  pending_fault_ = nullptr;

  // the ring's length and the drivers' noise come from the seed, on separate streams
  Rng length_rng(seed, 0);
  const double drawn = length_rng.Uniform(config_.length_min_m, config_.length_max_m);
  // a multiple of 4 cm: SUMO stores edge lengths in cm, so each quarter is then exact
  length_m_ = std::round(drawn * 25.0) / 25.0;
  noise_rng_ = Rng(seed, 1);

  const std::string net =
      internal::RingNetwork(dir_.path(), length_m_, netconvert_, dir_.path() + "/netconvert.log");
  std::vector<std::string> args =
      internal::CommonSumoArgs(config_.step_length_s, seed, log_path_, config_.sumo_verbose);
  args.insert(args.end(), {"--net-file", net, "--additional-files", additional_path_});
  session_.Load(args);

  // vehicles evenly spaced and at rest; vehicle i+1 drives ahead of vehicle i
  const double edge_m = length_m_ / internal::kRingEdges;
  const double spacing_m = length_m_ / n_;
  try {
    for (int i = 0; i < n_; ++i) {
      // fronts start a vehicle length past the ring's origin so no vehicle straddles it
      start_pos_m_[i] = kVehicleLengthM + 0.1 + i * spacing_m;
      const int edge =
          std::min(static_cast<int>(start_pos_m_[i] / edge_m), internal::kRingEdges - 1);
      libsumo::Vehicle::add(ids_[i], internal::RingRouteId(edge), i == 0 ? "controlled" : "human",
                            "now", "0", std::to_string(start_pos_m_[i] - edge * edge_m), "0");
    }
    libsumo::Simulation::step();
    CHER_THROW_UNLESS(libsumo::Vehicle::getIDCount() == n_, "SUMO inserted ",
                      libsumo::Vehicle::getIDCount(), " of the ring's ", n_, " vehicles");
    for (int i = 0; i < n_; ++i) {
      libsumo::Vehicle::setSpeedMode(ids_[i], internal::kSpeedModeAllChecks);
      speed_[i] = libsumo::Vehicle::getSpeed(ids_[i]);
      pos_m_[i] = std::fmod(start_pos_m_[i] + libsumo::Vehicle::getDistance(ids_[i]), length_m_);
    }
    time_s_ = libsumo::Simulation::getTime();
  } catch (const libsumo::TraCIException& e) {
    CHER_THROW_UNLESS(false, "SUMO could not set up the ring of ", length_m_, " m: ", e.what());
  }
  step_speeds_.Clear();
  for (double v : speed_) step_speeds_.Add(v);
  WriteFrame();
  frames_.fill(frames_[newest_frame_]);

  // warm-up: the controlled vehicle drives as a human; a fault is reported by the first Step
  record_now_ = config_.record_space_time && config_.record_warmup;
  record_written_ = false;
  record_tick_ = 0;
  if (config_.record_space_time) {
    recorder_.Start(static_cast<size_t>(n_) *
                    (config_.horizon + (config_.record_warmup ? config_.warmup_steps : 0) + 1));
  }
  events_ = {};
  for (int w = 0; w < config_.warmup_steps && pending_fault_ == nullptr; ++w) {
    pending_fault_ = Advance(0.0, true, false);
  }
  record_now_ = config_.record_space_time;
  episode_step_ = 0;
  episode_live_ = true;
  episode_speeds_.Clear();
  for (double v : speed_) episode_speeds_.Add(v);
  FillInfo();
  FillObservation(obs);
}

const char* RingRoadEnv::Advance(double accel, bool as_human, bool count_events) {
  const double dt = config_.step_length_s;
  const double noise_scale = config_.noise_std * std::sqrt(dt);
  try {
    // commands: IDM plus Gaussian noise for humans, the action for the controlled vehicle
    for (int i = 0; i < n_; ++i) {
      const int leader = (i + 1) % n_;
      const double gap_m =
          std::fmod(pos_m_[leader] - pos_m_[i] + length_m_, length_m_) - kVehicleLengthM;
      double a = accel;
      if (i != 0 || as_human) {
        a = IdmAcceleration(config_.idm, speed_[i], speed_[leader], gap_m, kRoadSpeedLimitMps) +
            noise_scale * noise_rng_.Normal();
      }
      command_[i] = std::max(0.0, speed_[i] + a * dt);
      libsumo::Vehicle::setSpeed(ids_[i], command_[i]);
    }
    libsumo::Simulation::step();

    // faults: none of these may happen on a closed ring with teleports off
    const int teleports = libsumo::Simulation::getStartingTeleportNumber();
    events_.teleports += teleports;
    if (teleports > 0) return "teleport";
    const int colliding = libsumo::Simulation::getCollidingVehiclesNumber();
    events_.collisions += colliding;
    if (colliding > 0) return "collision";
    if (libsumo::Vehicle::getIDCount() != n_) return "vehicle_lost";

    // state, events and the record
    time_s_ = libsumo::Simulation::getTime();
    step_speeds_.Clear();
    for (int i = 0; i < n_; ++i) {
      const double v = libsumo::Vehicle::getSpeed(ids_[i]);
      if (count_events) {
        if ((speed_[i] - v) / dt > internal::kEmergencyDecelMps2) ++events_.emergency_brakes;
        if (std::abs(v - command_[i]) > internal::kInterventionToleranceMps) {
          ++events_.safety_interventions;
        }
        episode_speeds_.Add(v);
      }
      speed_[i] = v;
      pos_m_[i] = std::fmod(start_pos_m_[i] + libsumo::Vehicle::getDistance(ids_[i]), length_m_);
      step_speeds_.Add(v);
      if (record_now_ && record_tick_ % config_.record_every_steps == 0) {
        recorder_.Add({time_s_, i, pos_m_[i], v, i == 0});
      }
    }
    if (record_now_) ++record_tick_;
  } catch (const std::exception& e) {
    std::cerr << "cher ring: SUMO error at t=" << time_s_ << " s: " << e.what() << "\n";
    // a vehicle that vanished makes the next call on it fail: name that, not the symptom
    const bool lost = libsumo::Simulation::isLoaded() && libsumo::Vehicle::getIDCount() != n_;
    return lost ? "vehicle_lost" : "simulator_error";
  }
  WriteFrame();
  return nullptr;
}

void RingRoadEnv::WriteFrame() {
  const int leader = 1 % n_;
  const int follower = n_ - 1;
  const auto gap = [this](int ahead, int behind) {
    return std::fmod(pos_m_[ahead] - pos_m_[behind] + length_m_, length_m_) - kVehicleLengthM;
  };
  newest_frame_ = (newest_frame_ + 1) % kFrames;
  frames_[newest_frame_] = {speed_[0], speed_[leader], gap(leader, 0), speed_[follower],
                            gap(0, follower)};
}

void RingRoadEnv::FillObservation(Observation* obs) const {
  CHER_THROW_UNLESS(obs != nullptr && static_cast<int>(obs->worker.size()) == spec_.obs_dim,
                    "ring observation must hold ", spec_.obs_dim, " worker values, got ",
                    obs == nullptr ? 0 : obs->worker.size());
  for (int k = 0; k < kFrames; ++k) {
    const auto& frame = frames_[(newest_frame_ - k + kFrames) % kFrames];
    std::copy(frame.begin(), frame.end(), obs->worker.begin() + k * kFrameSize);
  }
}

void RingRoadEnv::FillInfo() {
  const bool faulted = events_.collisions > 0 || events_.teleports > 0 || pending_fault_ != nullptr;
  info_[kSuccess] = faulted ? 0.0 : 1.0;
  info_[kSpeedMean] = step_speeds_.mean();
  info_[kSpeedStd] = step_speeds_.stddev();
  info_[kSpeedMin] = step_speeds_.minimum();
  info_[kEpisodeSpeedMean] = episode_speeds_.mean();
  info_[kEpisodeSpeedStd] = episode_speeds_.stddev();
  info_[kEpisodeSpeedMin] = episode_speeds_.minimum();
  info_[kCollisions] = static_cast<double>(events_.collisions);
  info_[kEmergencyBrakes] = static_cast<double>(events_.emergency_brakes);
  info_[kTeleports] = static_cast<double>(events_.teleports);
  info_[kSafetyInterventions] = static_cast<double>(events_.safety_interventions);
  info_[kVehicles] = n_;
  info_[kRingLength] = length_m_;
}

StepOutcome RingRoadEnv::Step(std::span<const double> action, Observation* obs) {
  CHER_THROW_UNLESS(action.size() == 1, "ring action has ", action.size(), " values, expected 1");
  CHER_THROW_UNLESS(std::isfinite(action[0]), "ring action is ", action[0], ", expected finite");
  CHER_THROW_UNLESS(episode_live_, "ring Step without a live episode: call Reset first");
  CHER_THROW_UNLESS(session_.owns(),
                    "another traffic environment in this process took over libsumo (one "
                    "simulation per process); call Reset before stepping this one");
  double accel = action[0];
  if (accel < spec_.action_low[0] || accel > spec_.action_high[0]) {
    ++clipped_actions_;
    accel = std::clamp(accel, spec_.action_low[0], spec_.action_high[0]);
  }

  StepOutcome out;
  const char* fault = pending_fault_;
  const double speed_before = speed_[0];
  if (fault == nullptr) fault = Advance(accel, config_.controlled_as_human, true);
  ++episode_step_;
  if (fault != nullptr) {
    pending_fault_ = fault;
    ++simulator_faults_;
    out.truncated = true;
    out.truncation_reason = fault;
    std::cerr << "cher ring: episode truncated (" << fault << ") at step " << episode_step_
              << ", t=" << time_s_ << " s, ring " << length_m_ << " m; SUMO log " << log_path_
              << "\n";
  } else if (episode_step_ >= spec_.horizon) {
    out.truncated = true;
    out.truncation_reason = "horizon";
  }
  if (fault == nullptr) {
    const double mean_speed = step_speeds_.mean();
    out.reward = 0.1 * mean_speed * mean_speed;
    // the controlled vehicle's commanded acceleration (its IDM's when driven as a human)
    const double commanded = (command_[0] - speed_before) / config_.step_length_s;
    if (config_.acceleration_penalty) out.reward -= commanded * commanded;
    if (config_.stopping_penalty && speed_[0] <= kStoppedSpeedMps) out.reward -= kStoppingPenalty;
  }
  FillInfo();
  FillObservation(obs);
  if (out.truncated || out.done) {
    episode_live_ = false;
    FinishEpisode();
  }
  return out;
}

void RingRoadEnv::FinishEpisode() {
  if (config_.record_space_time && !record_written_ && !space_time_path_.empty() &&
      !recorder_.samples().empty()) {
    record_written_ = true;
    recorder_.WriteCsv(space_time_path_);
  }
}

void RingRoadEnv::SetEvalTarget(int index) {
  CHER_THROW_UNLESS(index == -1, "ring has no evaluation targets; index ", index,
                    " is out of range (only -1, the training distribution)");
}

}  // namespace cher::envs::traffic
