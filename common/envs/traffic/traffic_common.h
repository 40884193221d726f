#pragma once
/// @file
/// Small pieces the Ring Road and the Highway share: option parsing, speed statistics, event
/// counters and the SUMO settings both load with.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "common/envs/env.h"
#include "common/util/check.h"

namespace cher::envs::traffic::internal {

/// Reads named numeric options and rejects, by name, any that nobody asked for.
class ParamReader {
 public:
  /// Reads from `params` (EnvOptions::params) for environment `env_name`.
  ParamReader(const std::map<std::string, double>& params, std::string env_name)
      : params_(params), env_name_(std::move(env_name)) {}

  /// The value of `key`, or `fallback` when absent; @throws cher::Error when it lies outside
  /// [lo, hi] or is not finite.
  double Get(const std::string& key, double fallback, double lo, double hi) {
    known_.insert(key);
    const auto it = params_.find(key);
    if (it == params_.end()) return fallback;
    CHER_THROW_UNLESS(std::isfinite(it->second) && it->second >= lo && it->second <= hi, env_name_,
                      " option '", key, "' is ", it->second, ", expected a value in [", lo, ", ",
                      hi, "]");
    return it->second;
  }

  /// An integer option (the value must be whole).
  int GetInt(const std::string& key, int fallback, int lo, int hi) {
    const double value = Get(key, fallback, lo, hi);
    CHER_THROW_UNLESS(value == std::floor(value), env_name_, " option '", key, "' is ", value,
                      ", expected a whole number");
    return static_cast<int>(value);
  }

  /// A 0/1 option.
  bool GetFlag(const std::string& key, bool fallback) {
    return GetInt(key, fallback ? 1 : 0, 0, 1) == 1;
  }

  /// @throws cher::Error naming every option that was given but not read, and the known ones.
  void Finish() const {
    std::string unknown;
    for (const auto& [key, value] : params_) {
      if (!known_.contains(key)) unknown += (unknown.empty() ? "" : ", ") + key;
    }
    std::string known;
    for (const auto& key : known_) known += (known.empty() ? "" : ", ") + key;
    CHER_THROW_UNLESS(unknown.empty(), env_name_, " does not know the option(s) ", unknown,
                      "; known: ", known);
  }

  /// The environment the options are for.
  const std::string& env_name() const { return env_name_; }

 private:
  const std::map<std::string, double>& params_;
  std::string env_name_;
  std::set<std::string> known_;
};

/// Reads the options every traffic task has into `config`, whose fields hold the task's defaults:
/// the warm-up, the drivers' noise, the controlled vehicles' penalties and human driving, the
/// space-time record and SUMO's verbosity. Then rejects any option nobody read and applies
/// EnvOptions::horizon, so a task reads its own options first. @throws cher::Error for an unknown
/// or bad option or a horizon below 1.
template <typename Config>
void ReadSharedOptions(const EnvOptions& options, ParamReader& params, Config& config) {
  config.warmup_steps = params.GetInt("warmup_steps", config.warmup_steps, 0, 1000000);
  config.noise_std = params.Get("noise_std", config.noise_std, 0.0, 10.0);
  config.controlled_as_human = params.GetFlag("controlled_as_human", config.controlled_as_human);
  config.acceleration_penalty = params.GetFlag("acceleration_penalty", config.acceleration_penalty);
  config.stopping_penalty = params.GetFlag("stopping_penalty", config.stopping_penalty);
  config.record_space_time = params.GetFlag("record_space_time", config.record_space_time);
  config.record_warmup = params.GetFlag("record_warmup", config.record_warmup);
  config.sumo_verbose = params.GetFlag("sumo_verbose", config.sumo_verbose);
  params.Finish();
  if (options.horizon) config.horizon = *options.horizon;
  CHER_THROW_UNLESS(config.horizon > 0, params.env_name(), " horizon is ", config.horizon,
                    ", expected > 0");
}

/// Mean, spread and minimum of speeds pooled over vehicles (and steps).
struct SpeedStats {
  double sum = 0.0;
  double sum_sq = 0.0;
  int64_t count = 0;
  double min = std::numeric_limits<double>::infinity();

  void Clear() { *this = SpeedStats{}; }
  void Add(double v) {
    sum += v;
    sum_sq += v * v;
    ++count;
    min = std::min(min, v);
  }
  double mean() const { return count > 0 ? sum / static_cast<double>(count) : 0.0; }
  /// Population standard deviation.
  double stddev() const {
    if (count == 0) return 0.0;
    const double m = mean();
    return std::sqrt(std::max(0.0, sum_sq / static_cast<double>(count) - m * m));
  }
  double minimum() const { return count > 0 ? min : 0.0; }
};

/// A deceleration beyond this counts as an emergency brake: SUMO's default passenger-car
/// deceleration; IDM's comfortable deceleration is 2 m/s².
inline constexpr double kEmergencyDecelMps2 = 4.5;

/// SUMO's realised speed differing from the commanded one by more than this counts as an
/// intervention of its safety checks.
inline constexpr double kInterventionToleranceMps = 1e-3;

/// Episode counters of unsafe or unusual events.
struct EventCounters {
  int64_t collisions = 0;            ///< SUMO-detected collisions
  int64_t emergency_brakes = 0;      ///< vehicle-steps braking harder than kEmergencyDecelMps2
  int64_t teleports = 0;             ///< SUMO teleports (disabled, so a fault when seen)
  int64_t safety_interventions = 0;  ///< vehicle-steps where SUMO's checks changed our command

  /// Counts one vehicle's SUMO step of `dt` s, in which its speed went from `before` to `after`
  /// where `commanded` was asked: an emergency brake, an intervention of SUMO's checks.
  void CountSpeedChange(double before, double after, double commanded, double dt) {
    if ((before - after) / dt > kEmergencyDecelMps2) ++emergency_brakes;
    if (std::abs(after - commanded) > kInterventionToleranceMps) ++safety_interventions;
  }
};

/// h-baselines' stopping penalty: 5 for a controlled vehicle at 1 m/s or less (the ring's
/// default, the highway's option).
inline constexpr double kStoppedSpeedMps = 1.0;
inline constexpr double kStoppingPenalty = 5.0;

/// Speed mode of every commanded vehicle: all of SUMO's checks on (safe speed, maximum
/// acceleration and deceleration, right of way, red lights).
inline constexpr int kSpeedModeAllChecks = 31;

/// Every vehicle's length, m: the `length` of VehicleTypesXml (gaps are front to front less it).
inline constexpr double kVehicleLengthM = 5.0;

/// Vehicle types shared by both networks. Krauss with sigma 0 is only SUMO's safety envelope
/// (its safe speed lets a vehicle stop behind its leader at 7.5 m/s²): the speeds themselves are
/// ours, set every step. speedDev 0 keeps every vehicle's speed limit exactly the road's.
inline std::string VehicleTypesXml() {
  const std::string common =
      "accel=\"3.0\" decel=\"7.5\" emergencyDecel=\"9.0\" sigma=\"0\" tau=\"1.0\" minGap=\"0\" "
      "length=\"5\" maxSpeed=\"30\" speedFactor=\"1\" speedDev=\"0\" carFollowModel=\"Krauss\"";
  return "  <vType id=\"human\" " + common + " color=\"1,1,1\"/>\n  <vType id=\"controlled\" " +
         common + " color=\"1,0,0\"/>\n";
}

/// The `sumo` arguments both environments load with: collisions only on real overlap and only
/// warned about (we end the episode ourselves), teleports off, quiet unless `verbose` (then
/// SUMO prints its messages and warnings; otherwise messages go to `log_path`, warnings nowhere).
inline std::vector<std::string> CommonSumoArgs(double step_length_s, uint64_t seed,
                                               const std::string& log_path, bool verbose) {
  std::vector<std::string> args = {"--step-length",
                                   std::to_string(step_length_s),
                                   "--seed",
                                   std::to_string(seed % 2147483647ULL),
                                   "--time-to-teleport",
                                   "-1",
                                   "--collision.action",
                                   "warn",
                                   "--collision.mingap-factor",
                                   "0",
                                   "--collision.check-junctions",
                                   "true",
                                   "--xml-validation",
                                   "never",
                                   "--no-step-log",
                                   "true",
                                   "--duration-log.disable",
                                   "true"};
  if (!verbose) {
    // SUMO prints warnings to the console even with --log; our own line reports faults
    args.insert(args.end(), {"--log", log_path, "--no-warnings", "true"});
  }
  return args;
}

}  // namespace cher::envs::traffic::internal
