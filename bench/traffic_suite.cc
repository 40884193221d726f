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

// The highway through bare libsumo, doing the environment's physics per environment step: the
// same network, SUMO options (ballistic updates) and inflow; sims_per_step (3) SUMO steps each
// with IDM (v0 30) + noise for humans, the next speed capped at the edge's limit, and the zero
// action (with get_rl_accel's low-speed shift) for slotted controlled vehicles; the same reads
// after each SUMO step; the slots updated after each environment step. Warm-up as the
// environment's: warmup_steps SUMO steps with everyone driving as a human. No observation,
// reward or statistics.
double BareHighwayRate(double min_time_s) {
  const envs::traffic::HighwayConfig config;
  const internal::HighwayLayout& layout = config.layout;
  const internal::TempDir dir("cher-bench-highway-");
  const std::string net = internal::HighwayNetwork(
      dir.path(), layout, internal::FindSumoTool("netconvert"), dir.path() + "/netconvert.log");
  const double dt = config.step_length_s;
  std::vector<std::string> args = internal::CommonSumoArgs(dt, 1, dir.path() + "/sumo.log", false);
  args.insert(args.end(),
              {"--net-file", net, "--additional-files", internal::HighwayAdditional(dir.path()),
               "--step-method.ballistic", "true"});
  libsumo::Simulation::load(args);
  const double headway = 3600.0 / config.inflow_veh_per_h;
  const int every = config.controlled_every;
  const int capacity = 100000;
  std::vector<std::string> ids;
  for (int k = 0; k < capacity; ++k) {
    ids.emplace_back("v");
    ids.back() += std::to_string(k);
  }
  std::vector<double> start(capacity), pos(capacity), speed(capacity);
  int first = 0, departed = 0, added = 0;
  double next_insert = 0.0, time = 0.0;
  int64_t checks = 0;  // the environment's fault checks, read and kept
  // the slots: controlled vehicles (k % every == every - 1) take them in road order on reaching
  // the zone and keep them until past its end, so the slotted ones are those in [lo, hi)
  int lo = every - 1, hi = every - 1;
  Rng rng(1, 1);  // the environment's noise stream for seed 1
  const double noise = config.noise_std * std::sqrt(dt);
  const double max_accel = config.max_accel_mps2;
  bool warming_up = true;  // everyone drives as a human during the warm-up
  const auto sim_step = [&] {
    for (int k = first; k < departed; ++k) {
      double a = 0.0;
      if (!warming_up && k % every == every - 1 && k >= lo && k < hi) {
        if (speed[k] < max_accel * dt) a += max_accel - speed[k] / dt;
      } else {
        const bool lead = k > first;
        const double gap = lead ? pos[k - 1] - pos[k] - kVehicleLengthM : 1e4;
        const double limit =
            pos[k] < layout.highway_length_m ? layout.highway_speed_mps : layout.slow_speed_mps;
        a = IdmAcceleration(config.idm, speed[k], lead ? speed[k - 1] : speed[k], gap,
                            layout.highway_speed_mps) +
            noise * rng.Normal();
        a = std::min(a, (limit - speed[k]) / dt);
      }
      libsumo::Vehicle::setSpeed(ids[k], std::max(0.0, speed[k] + a * dt));
    }
    while (next_insert <= time + 1e-9 && added < capacity) {
      libsumo::Vehicle::add(ids[added], "r", added % every == every - 1 ? "controlled" : "human",
                            "now", "0", "base", "24.1");
      ++added;
      next_insert += headway;
    }
    libsumo::Simulation::step();
    checks += libsumo::Simulation::getStartingTeleportNumber();
    checks += libsumo::Simulation::getCollidingVehiclesNumber();
    first += libsumo::Simulation::getArrivedNumber();
    const int fresh = departed;
    departed += libsumo::Simulation::getDepartedNumber();
    checks += libsumo::Vehicle::getIDCount() != departed - first ? 1 : 0;
    time = libsumo::Simulation::getTime();
    for (int k = first; k < departed; ++k) {
      const double v = libsumo::Vehicle::getSpeed(ids[k]);
      if (k >= fresh) {
        start[k] = libsumo::Vehicle::getLanePosition(ids[k]);
        libsumo::Vehicle::setSpeedMode(ids[k], internal::kSpeedModeAllChecks);
      }
      speed[k] = v;
      pos[k] = start[k] + libsumo::Vehicle::getDistance(ids[k]);
    }
  };
  const auto update_slots = [&] {
    // single lane, FIFO: the front-most slotted vehicle leaves first
    while (lo < hi && (lo < first || pos[lo] > config.zone_end_m)) lo += every;
    while ((hi - lo) / every < config.slots && hi < departed) {
      if (hi >= first && pos[hi] < config.zone_start_m) break;
      const int k = hi;
      hi += every;
      // one past the zone before its turn is never controlled (the slots are empty then)
      if (k < first || pos[k] >= config.zone_end_m) lo = hi;
    }
  };
  for (int w = 0; w < config.warmup_steps; ++w) sim_step();
  warming_up = false;
  update_slots();
  const double rate = TimeSteps(min_time_s, [&] {
    for (int sim = 0; sim < config.sims_per_step; ++sim) sim_step();
    update_slots();
  });
  libsumo::Simulation::close();
  if (checks > 0) std::cerr << "bare highway: " << checks << " SUMO faults while timing\n";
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
