// Traffic environment step rates against a bare libsumo loop doing the same step
// (DESIGN.md §7). libsumo runs one simulation per process, so every measurement closes its
// simulation before the next one starts.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <libsumo/libsumo.h>

#include "bench/bench_row.h"
#include "bench/suites.h"
#include "common/envs/traffic/highway_env.h"
#include "common/envs/traffic/idm.h"
#include "common/envs/traffic/ring_road_env.h"
#include "common/envs/traffic/sumo_session.h"
#include "common/envs/traffic/traffic_common.h"
#include "common/envs/traffic/traffic_networks.h"
#include "common/util/rng.h"

namespace cher::bench {
namespace {

using Clock = std::chrono::steady_clock;
using envs::traffic::IdmAcceleration;
using envs::traffic::IdmParams;
namespace internal = envs::traffic::internal;

constexpr int kWarmupSteps = 1500;
constexpr double kVehicleLengthM = 5.0;

// Steps `step` until `min_time_s` has passed (checking the clock every 100 steps); steps per s.
template <typename StepFn>
double TimeSteps(double min_time_s, StepFn step) {
  const auto start = Clock::now();
  int64_t steps = 0;
  double elapsed = 0.0;
  do {
    for (int i = 0; i < 100; ++i) step();
    steps += 100;
    elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  } while (elapsed < min_time_s);
  return static_cast<double>(steps) / elapsed;
}

// Our environment after its warm-up, stepped with a zero action; destroyed (SUMO closed) after.
template <typename Env>
double EnvRate(double min_time_s) {
  envs::EnvOptions options;
  options.horizon = 200000;  // never reached: the timing stops first
  auto env = std::make_unique<Env>(options);
  envs::Observation obs = envs::Observation::For(env->spec());
  env->Reset(1, &obs);
  const std::vector<double> action(env->spec().action_dim(), 0.0);
  return TimeSteps(min_time_s, [&] { env->Step(action, &obs); });
}

// The ring through bare libsumo: the same network, vehicles, IDM + noise commands, speed and
// odometer reads, with no environment around it.
double BareRingRate(double min_time_s) {
  const internal::TempDir dir("cher-bench-ring-");
  // the length the environment draws for seed 1, so both step the same network
  Rng length_rng(1, 0);
  const double length = std::round(length_rng.Uniform(220.0, 270.0) * 25.0) / 25.0;
  const std::string net = internal::RingNetwork(
      dir.path(), length, internal::FindSumoTool("netconvert"), dir.path() + "/netconvert.log");
  std::vector<std::string> args = internal::CommonSumoArgs(0.2, 1, dir.path() + "/sumo.log", false);
  args.insert(args.end(),
              {"--net-file", net, "--additional-files", internal::RingAdditional(dir.path())});
  libsumo::Simulation::load(args);
  const int n = 22;
  const double dt = 0.2;
  const double edge = length / internal::kRingEdges;
  std::vector<std::string> ids;
  std::vector<double> start(n), pos(n), speed(n, 0.0);
  for (int i = 0; i < n; ++i) {
    ids.emplace_back(i == 0 ? "c" : "h");
    ids.back() += std::to_string(i);
    start[i] = kVehicleLengthM + 0.1 + i * length / n;
    const int e = std::min(static_cast<int>(start[i] / edge), internal::kRingEdges - 1);
    libsumo::Vehicle::add(ids[i], internal::RingRouteId(e), i == 0 ? "controlled" : "human", "now",
                          "0", std::to_string(start[i] - e * edge), "0");
  }
  libsumo::Simulation::step();
  for (int i = 0; i < n; ++i) {
    libsumo::Vehicle::setSpeedMode(ids[i], internal::kSpeedModeAllChecks);
    pos[i] = start[i];
  }
  const IdmParams idm;
  Rng rng(1);
  const double noise = 0.2 * std::sqrt(dt);
  bool warming_up = true;  // the controlled vehicle drives as a human during the warm-up
  const auto step = [&] {
    for (int i = 0; i < n; ++i) {
      const int leader = (i + 1) % n;
      const double gap = std::fmod(pos[leader] - pos[i] + length, length) - kVehicleLengthM;
      const double a =
          i == 0 && !warming_up
              ? 0.0
              : IdmAcceleration(idm, speed[i], speed[leader], gap, 30.0) + noise * rng.Normal();
      libsumo::Vehicle::setSpeed(ids[i], std::max(0.0, speed[i] + a * dt));
    }
    libsumo::Simulation::step();
    for (int i = 0; i < n; ++i) {
      speed[i] = libsumo::Vehicle::getSpeed(ids[i]);
      pos[i] = std::fmod(start[i] + libsumo::Vehicle::getDistance(ids[i]), length);
    }
  };
  for (int w = 0; w < kWarmupSteps; ++w) step();
  warming_up = false;
  const double rate = TimeSteps(min_time_s, step);
  libsumo::Simulation::close();
  return rate;
}

// The highway through bare libsumo: the same network and inflow, IDM + noise for every vehicle
// (controlled ones with a zero action), FIFO bookkeeping of departures and arrivals.
double BareHighwayRate(double min_time_s) {
  const internal::TempDir dir("cher-bench-highway-");
  const internal::HighwayLayout layout;
  const std::string net = internal::HighwayNetwork(
      dir.path(), layout, internal::FindSumoTool("netconvert"), dir.path() + "/netconvert.log");
  std::vector<std::string> args = internal::CommonSumoArgs(0.4, 1, dir.path() + "/sumo.log", false);
  args.insert(args.end(),
              {"--net-file", net, "--additional-files", internal::HighwayAdditional(dir.path())});
  libsumo::Simulation::load(args);
  const double dt = 0.4;
  const double headway = 3600.0 / 2215.0;
  const int capacity = 100000;
  std::vector<std::string> ids;
  for (int k = 0; k < capacity; ++k) {
    ids.emplace_back("v");
    ids.back() += std::to_string(k);
  }
  std::vector<double> start(capacity), pos(capacity), speed(capacity);
  int first = 0, departed = 0, added = 0;
  double next_insert = 0.0, time = 0.0;
  const IdmParams idm;
  Rng rng(1);
  const double noise = 0.3 * std::sqrt(dt);
  const auto step = [&] {
    for (int k = first; k < departed; ++k) {
      const bool lead = k > first;
      const double gap = lead ? pos[k - 1] - pos[k] - kVehicleLengthM : 1e4;
      const double limit = pos[k] < layout.highway_length_m ? 30.0 : 6.0;
      const double a =
          (k % 12 == 11 && pos[k] >= 500.0 && pos[k] < 2300.0)
              ? 0.0
              : IdmAcceleration(idm, speed[k], lead ? speed[k - 1] : speed[k], gap, limit) +
                    noise * rng.Normal();
      libsumo::Vehicle::setSpeed(ids[k], std::max(0.0, speed[k] + a * dt));
    }
    while (next_insert <= time + 1e-9 && added < capacity) {
      libsumo::Vehicle::add(ids[added], "r", added % 12 == 11 ? "controlled" : "human", "now", "0",
                            "base", "24.1");
      ++added;
      next_insert += headway;
    }
    libsumo::Simulation::step();
    first += libsumo::Simulation::getArrivedNumber();
    const int fresh = departed;
    departed += libsumo::Simulation::getDepartedNumber();
    time = libsumo::Simulation::getTime();
    for (int k = first; k < departed; ++k) {
      if (k >= fresh) {
        start[k] = libsumo::Vehicle::getLanePosition(ids[k]);
        libsumo::Vehicle::setSpeedMode(ids[k], internal::kSpeedModeAllChecks);
      }
      speed[k] = libsumo::Vehicle::getSpeed(ids[k]);
      pos[k] = start[k] + libsumo::Vehicle::getDistance(ids[k]);
    }
  };
  for (int w = 0; w < kWarmupSteps; ++w) step();
  const double rate = TimeSteps(min_time_s, step);
  libsumo::Simulation::close();
  return rate;
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const size_t mid = values.size() / 2;
  return values.size() % 2 == 1 ? values[mid] : 0.5 * (values[mid - 1] + values[mid]);
}

// Alternates ours and the reference `repetitions` times, so both see the same machine state.
template <typename OursFn, typename ReferenceFn>
BenchRow Measure(const std::string& name, const BenchOptions& options, OursFn ours,
                 ReferenceFn reference) {
  std::vector<double> ours_rates;
  std::vector<double> reference_rates;
  for (int r = 0; r < std::max(1, options.repetitions); ++r) {
    ours_rates.push_back(ours(options.min_time_s));
    reference_rates.push_back(reference(options.min_time_s));
    std::cerr << name << " repetition " << r + 1 << ": env " << ours_rates.back()
              << " steps/s, bare libsumo " << reference_rates.back() << " steps/s\n";
  }
  return {name, Median(ours_rates), Median(reference_rates), Unit::kPerS};
}

}  // namespace

/// Rows env_step_ring_vs_raw and env_step_highway_vs_raw: environment steps per second after the
/// warm-up (zero action) against a bare libsumo loop on the same network (DESIGN.md §7).
std::vector<BenchRow> RunTrafficSuite(const BenchOptions& options) {
  std::vector<BenchRow> rows;
  rows.push_back(
      Measure("env_step_ring_vs_raw", options, EnvRate<envs::traffic::RingRoadEnv>, BareRingRate));
  rows.push_back(Measure("env_step_highway_vs_raw", options, EnvRate<envs::traffic::HighwayEnv>,
                         BareHighwayRate));
  return rows;
}

std::vector<BenchRow> RunEnvsSuite(const BenchOptions& options) {
  std::vector<BenchRow> rows = RunMujocoSuite(options);
  for (BenchRow& row : RunTrafficSuite(options)) rows.push_back(std::move(row));
  return rows;
}

}  // namespace cher::bench
