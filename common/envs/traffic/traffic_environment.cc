#include "common/envs/traffic/traffic_environment.h"

#include <algorithm>
#include <cmath>
#include <iostream>

#include <libsumo/libsumo.h>

#include "common/util/check.h"

namespace cher::envs::traffic {
namespace {

// The drivers' noise is stream 1 of the reset seed; the ring draws its length from stream 0.
constexpr uint64_t kNoiseStream = 1;

// Positions of the speed values in info_; the order is the one of LayOutInfo's names.
enum SpeedInfoIndex {
  kSuccess,
  kSpeedMean,
  kSpeedStd,
  kSpeedMin,
  kEpisodeSpeedMean,
  kEpisodeSpeedStd,
  kEpisodeSpeedMin,
  kSpeedInfoEnd,
};

}  // namespace

TrafficEnvironment::TrafficEnvironment(const std::string& name)
    : dir_("cher-" + name + "-"), log_path_(dir_.path() + "/sumo.log") {
  static_assert(kSpeedInfoEnd == kSpeedInfoCount);
  spec_.name = name;
  spec_.has_success = false;
  spec_.eval_extras = {"episode_speed_mean_mps", "episode_speed_std_mps", "safety_interventions"};
}

TrafficEnvironment::~TrafficEnvironment() {
  try {
    FinishEpisode();
  } catch (const std::exception& e) {
    std::cerr << "cher " << spec_.name << ": " << e.what() << "\n";
  }
}

void TrafficEnvironment::Reset(uint64_t seed, Observation* obs) {
  FinishEpisode();  // an episode cut short by this reset still writes its record
  episode_live_ = false;
  pending_fault_ = nullptr;
  events_ = {};
  noise_rng_ = Rng(seed, kNoiseStream);
  clipped_action_.assign(spec_.action_low.size(), 0.0);
  LoadEpisode(seed);
  // the episode proper starts after the warm-up: its record, its speeds and its steps
  record_now_ = recording_.on;
  episode_step_ = 0;
  episode_live_ = true;
  episode_speeds_.Clear();
  for (double v : road_speeds()) episode_speeds_.Add(v);
  FillInfo();
  CheckObservation(obs);
  FillObservation(obs);
}

StepOutcome TrafficEnvironment::Step(std::span<const double> action, Observation* obs) {
  const std::string& name = spec_.name;
  CHER_THROW_UNLESS(static_cast<int>(action.size()) == spec_.action_dim(), name, " action has ",
                    action.size(), " values, expected ", spec_.action_dim());
  for (double a : action) {
    CHER_THROW_UNLESS(std::isfinite(a), name, " action value ", a, " is not finite");
  }
  CHER_THROW_UNLESS(episode_live_, name, " Step without a live episode: call Reset first");
  CHER_THROW_UNLESS(session_.owns(),
                    "another traffic environment in this process took over libsumo (one "
                    "simulation per process); call Reset before stepping this one");
  for (size_t d = 0; d < action.size(); ++d) {
    double a = action[d];
    if (a < spec_.action_low[d] || a > spec_.action_high[d]) {
      ++clipped_actions_;
      a = std::clamp(a, spec_.action_low[d], spec_.action_high[d]);
    }
    clipped_action_[d] = a;
  }

  StepOutcome out;
  const char* fault = pending_fault_;
  if (fault == nullptr) fault = Simulate(clipped_action_);
  ++episode_step_;
  if (fault != nullptr) {
    pending_fault_ = fault;
    ++simulator_faults_;
    out.truncated = true;
    out.truncation_reason = fault;
    std::cerr << "cher " << name << ": episode truncated (" << fault << ") at step "
              << episode_step_ << ", t=" << time_s_ << " s";
    DescribeFault(std::cerr);
    std::cerr << "; SUMO log " << log_path_ << "\n";
  } else if (episode_step_ >= spec_.horizon) {
    out.truncated = true;
    out.truncation_reason = "horizon";
  }
  // a faulted step gives no reward: its state is not one the action led to
  if (fault == nullptr) out.reward = Reward();
  AfterStep(fault != nullptr);
  FillInfo();
  CheckObservation(obs);
  FillObservation(obs);
  if (out.truncated || out.done) {
    episode_live_ = false;
    FinishEpisode();
  }
  return out;
}

void TrafficEnvironment::SetEvalTarget(int index) {
  CHER_THROW_UNLESS(index == -1, spec_.name, " has no evaluation targets; index ", index,
                    " is out of range (only -1, the training distribution)");
}

void TrafficEnvironment::StartRecord(SpaceTimeRecording recording, size_t expected_samples) {
  recording_ = recording;
  record_now_ = recording_.on && recording_.include_warmup;
  record_written_ = false;
  if (recording_.on) recorder_.Start(expected_samples);
}

const char* TrafficEnvironment::CountTeleportsAndCollisions() {
  // neither may happen with teleports off and our speeds inside SUMO's checks
  const int teleports = libsumo::Simulation::getStartingTeleportNumber();
  events_.teleports += teleports;
  if (teleports > 0) return "teleport";
  const int colliding = libsumo::Simulation::getCollidingVehiclesNumber();
  events_.collisions += colliding;
  if (colliding > 0) return "collision";
  return nullptr;
}

const char* TrafficEnvironment::SumoErrorFault(const std::exception& e,
                                               int vehicles_expected) const {
  std::cerr << "cher " << spec_.name << ": SUMO error at t=" << time_s_ << " s: " << e.what()
            << "\n";
  // a vehicle that vanished makes the next call on it fail: name that, not the symptom
  const bool lost =
      libsumo::Simulation::isLoaded() && libsumo::Vehicle::getIDCount() != vehicles_expected;
  return lost ? "vehicle_lost" : "simulator_error";
}

void TrafficEnvironment::LayOutInfo(const std::vector<std::string>& before_events,
                                    const std::vector<std::string>& after_events) {
  std::vector<std::string>& names = spec_.info_names;
  names = {"success",
           "speed_mean_mps",
           "speed_std_mps",
           "speed_min_mps",
           "episode_speed_mean_mps",
           "episode_speed_std_mps",
           "episode_speed_min_mps"};
  CHER_DEMAND(static_cast<int>(names.size()) == kSpeedInfoCount);
  names.insert(names.end(), before_events.begin(), before_events.end());
  events_info_at_ = static_cast<int>(names.size());
  names.insert(names.end(),
               {"collisions", "emergency_brakes", "teleports", "safety_interventions"});
  names.insert(names.end(), after_events.begin(), after_events.end());
  info_.assign(names.size(), 0.0);
}

void TrafficEnvironment::FillSharedInfo() {
  const bool faulted = events_.collisions > 0 || events_.teleports > 0 || pending_fault_ != nullptr;
  info_[kSuccess] = faulted ? 0.0 : 1.0;
  info_[kSpeedMean] = step_speeds_.mean();
  info_[kSpeedStd] = step_speeds_.stddev();
  info_[kSpeedMin] = step_speeds_.minimum();
  info_[kEpisodeSpeedMean] = episode_speeds_.mean();
  info_[kEpisodeSpeedStd] = episode_speeds_.stddev();
  info_[kEpisodeSpeedMin] = episode_speeds_.minimum();
  double* events = info_.data() + events_info_at_;
  events[0] = static_cast<double>(events_.collisions);
  events[1] = static_cast<double>(events_.emergency_brakes);
  events[2] = static_cast<double>(events_.teleports);
  events[3] = static_cast<double>(events_.safety_interventions);
}

void TrafficEnvironment::CheckObservation(const Observation* obs) const {
  CHER_THROW_UNLESS(obs != nullptr && static_cast<int>(obs->worker.size()) == spec_.obs_dim,
                    spec_.name, " observation must hold ", spec_.obs_dim, " worker values, got ",
                    obs == nullptr ? 0 : obs->worker.size());
}

void TrafficEnvironment::FinishEpisode() {
  if (recording_.on && !record_written_ && !space_time_path_.empty() &&
      !recorder_.samples().empty()) {
    record_written_ = true;
    recorder_.WriteCsv(space_time_path_);
  }
}

}  // namespace cher::envs::traffic
