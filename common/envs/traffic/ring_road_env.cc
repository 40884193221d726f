#include "common/envs/traffic/ring_road_env.h"

#include <algorithm>
#include <cmath>
#include <ostream>

#include <libsumo/libsumo.h>

#include "common/envs/traffic/traffic_networks.h"
#include "common/util/check.h"

namespace cher::envs::traffic {

RingRoadConfig RingRoadConfig::FromOptions(const EnvOptions& options) {
  RingRoadConfig c;
  internal::ParamReader params(options.params, "ring");
  c.human_vehicles = params.GetInt("human_vehicles", c.human_vehicles, 1, 200);
  c.length_min_m = params.Get("length_min_m", c.length_min_m, 50.0, 5000.0);
  c.length_max_m = params.Get("length_max_m", c.length_max_m, c.length_min_m, 5000.0);
  c.record_every_steps = params.GetInt("record_every_steps", c.record_every_steps, 1, 100000);
  internal::ReadSharedOptions(options, params, c);
  const double spacing_m = c.length_min_m / (c.human_vehicles + 1);
  CHER_THROW_UNLESS(spacing_m > internal::kVehicleLengthM + 0.5, "ring of ", c.length_min_m,
                    " m cannot hold ", c.human_vehicles + 1, " vehicles of ",
                    internal::kVehicleLengthM, " m");
  return c;
}

namespace {

constexpr double kRoadSpeedLimitMps = 30.0;
// the ring's length is drawn from this stream of the reset seed (the drivers' noise from 1)
constexpr uint64_t kLengthStream = 0;

// The ring's own info values, after the base's speed values and event counters (LayOutInfo).
enum InfoIndex {
  kVehicles = TrafficEnvironment::kSpeedInfoCount + TrafficEnvironment::kEventInfoCount,
  kRingLength,
  kInfoCount,
};

}  // namespace

RingRoadEnv::RingRoadEnv(const EnvOptions& options)
    : TrafficEnvironment("ring"), config_(RingRoadConfig::FromOptions(options)) {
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
  LayOutInfo({}, {"vehicles", "ring_length_m"});
  CHER_DEMAND(static_cast<int>(info_.size()) == kInfoCount);

  netconvert_ = internal::FindSumoTool("netconvert");
  additional_path_ = internal::RingAdditional(work_dir());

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

void RingRoadEnv::LoadEpisode(uint64_t seed) {
  Rng length_rng(seed, kLengthStream);
  const double drawn = length_rng.Uniform(config_.length_min_m, config_.length_max_m);
  // a multiple of 4 cm: SUMO stores edge lengths in cm, so each quarter is then exact
  length_m_ = std::round(drawn * 25.0) / 25.0;

  const std::string net =
      internal::RingNetwork(work_dir(), length_m_, netconvert_, work_dir() + "/netconvert.log");
  std::vector<std::string> args =
      internal::CommonSumoArgs(config_.step_length_s, seed, log_path(), config_.sumo_verbose);
  args.insert(args.end(), {"--net-file", net, "--additional-files", additional_path_});
  LoadSumo(args);

  // vehicles evenly spaced and at rest; vehicle i+1 drives ahead of vehicle i
  const double edge_m = length_m_ / internal::kRingEdges;
  const double spacing_m = length_m_ / n_;
  try {
    for (int i = 0; i < n_; ++i) {
      // fronts start a vehicle length past the ring's origin so no vehicle straddles it
      start_pos_m_[i] = internal::kVehicleLengthM + 0.1 + i * spacing_m;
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
  StartRecord({config_.record_space_time, config_.record_warmup},
              static_cast<size_t>(n_) *
                  (config_.horizon + (config_.record_warmup ? config_.warmup_steps : 0) + 1));
  record_tick_ = 0;
  for (int w = 0; w < config_.warmup_steps && pending_fault_ == nullptr; ++w) {
    pending_fault_ = Advance(0.0, true, false);
  }
}

const char* RingRoadEnv::Advance(double accel, bool as_human, bool count_events) {
  const double dt = config_.step_length_s;
  const double noise_scale = config_.noise_std * std::sqrt(dt);
  try {
    // commands: IDM plus Gaussian noise for humans, the action for the controlled vehicle
    for (int i = 0; i < n_; ++i) {
      const int leader = (i + 1) % n_;
      const double gap_m =
          std::fmod(pos_m_[leader] - pos_m_[i] + length_m_, length_m_) - internal::kVehicleLengthM;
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
    if (const char* fault = CountTeleportsAndCollisions()) return fault;
    if (libsumo::Vehicle::getIDCount() != n_) return "vehicle_lost";

    // state, events and the record
    time_s_ = libsumo::Simulation::getTime();
    step_speeds_.Clear();
    for (int i = 0; i < n_; ++i) {
      const double v = libsumo::Vehicle::getSpeed(ids_[i]);
      if (count_events) {
        events_.CountSpeedChange(speed_[i], v, command_[i], dt);
        episode_speeds_.Add(v);
      }
      speed_[i] = v;
      pos_m_[i] = std::fmod(start_pos_m_[i] + libsumo::Vehicle::getDistance(ids_[i]), length_m_);
      step_speeds_.Add(v);
      if (recording() && record_tick_ % config_.record_every_steps == 0) {
        Record({time_s_, i, pos_m_[i], v, i == 0});
      }
    }
    if (recording()) ++record_tick_;
  } catch (const std::exception& e) {
    return SumoErrorFault(e, n_);
  }
  WriteFrame();
  return nullptr;
}

void RingRoadEnv::WriteFrame() {
  const int leader = 1 % n_;
  const int follower = n_ - 1;
  const auto gap = [this](int ahead, int behind) {
    return std::fmod(pos_m_[ahead] - pos_m_[behind] + length_m_, length_m_) -
           internal::kVehicleLengthM;
  };
  newest_frame_ = (newest_frame_ + 1) % kFrames;
  frames_[newest_frame_] = {speed_[0], speed_[leader], gap(leader, 0), speed_[follower],
                            gap(0, follower)};
}

void RingRoadEnv::FillObservation(Observation* obs) const {
  for (int k = 0; k < kFrames; ++k) {
    const auto& frame = frames_[(newest_frame_ - k + kFrames) % kFrames];
    std::copy(frame.begin(), frame.end(), obs->worker.begin() + k * kFrameSize);
  }
}

void RingRoadEnv::FillInfo() {
  FillSharedInfo();
  info_[kVehicles] = n_;
  info_[kRingLength] = length_m_;
}

const char* RingRoadEnv::Simulate(std::span<const double> action) {
  speed_before_step_ = speed_[0];
  return Advance(action[0], config_.controlled_as_human, true);
}

double RingRoadEnv::Reward() const {
  const double mean_speed = step_speeds_.mean();
  double reward = 0.1 * mean_speed * mean_speed;
  // the controlled vehicle's commanded acceleration (its IDM's when driven as a human)
  const double commanded = (command_[0] - speed_before_step_) / config_.step_length_s;
  if (config_.acceleration_penalty) reward -= commanded * commanded;
  if (config_.stopping_penalty && speed_[0] <= internal::kStoppedSpeedMps) {
    reward -= internal::kStoppingPenalty;
  }
  return reward;
}

void RingRoadEnv::DescribeFault(std::ostream& out) const { out << ", ring " << length_m_ << " m"; }

}  // namespace cher::envs::traffic
