#pragma once
/// @file
/// The part every SUMO task shares: the private directory and the libsumo session, action checks
/// and clipping, the step's skeleton (fault truncation, horizon, reward only after a sound step),
/// the episode counters and speed statistics, the space-time record, and the absence of
/// evaluation targets. A task fills in the hooks. This header does not include libsumo.

#include <cstddef>
#include <cstdint>
#include <exception>
#include <iosfwd>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "common/envs/env.h"
#include "common/envs/traffic/space_time_recorder.h"
#include "common/envs/traffic/sumo_session.h"
#include "common/envs/traffic/traffic_common.h"
#include "common/util/rng.h"

namespace cher::envs::traffic {

/// Whether a task records the space-time diagram of its episodes, and from when.
struct SpaceTimeRecording {
  bool on = false;              ///< record every episode (option "record_space_time")
  bool include_warmup = false;  ///< start with the warm-up (option "record_warmup")
};

/// Base of the traffic environments. Reset and Step are here; a task loads its network, drives
/// its vehicles and scores the step through the hooks. Traffic tasks are scored by return and
/// speeds: "success" only marks an episode without a simulator fault.
class TrafficEnvironment : public Environment {
 public:
  /// Writes the space-time record of an episode left unfinished (see FinishEpisode).
  ~TrafficEnvironment() override;

  const EnvSpec& spec() const override { return spec_; }
  void Reset(uint64_t seed, Observation* obs) override;
  StepOutcome Step(std::span<const double> action, Observation* obs) override;
  std::span<const double> info() const override { return info_; }
  /// Traffic tasks have no evaluation targets: only -1, the training distribution, is accepted.
  void SetEvalTarget(int index) override;
  int64_t clipped_actions() const override { return clipped_actions_; }
  int64_t simulator_faults() const override { return simulator_faults_; }

  /// How many values open every traffic task's info: success (no simulator fault so far), then
  /// the step's and the episode's speed mean, spread and minimum.
  static constexpr int kSpeedInfoCount = 7;
  /// How many event counters follow them, after the task's values that come first (LayOutInfo):
  /// collisions, emergency brakes, teleports, safety interventions.
  static constexpr int kEventInfoCount = 4;

  /// Writes each episode's space-time record to `path` when the episode ends (needs the option
  /// "record_space_time" = 1); an empty path writes nothing.
  void SetSpaceTimePath(std::string path) { space_time_path_ = std::move(path); }

  /// The current episode's space-time record.
  const std::vector<SpaceTimeSample>& space_time() const { return recorder_.samples(); }

 protected:
  /// `name` is the registry name (spec().name, the prefix of messages and of the private
  /// directory `$TMPDIR/cher-<name>-XXXXXX`). @throws cher::Error when the directory cannot be
  /// made.
  explicit TrafficEnvironment(const std::string& name);

  /// Loads the episode's network into SUMO (LoadSumo), places the vehicles and runs the warm-up.
  /// A fault met in the warm-up goes into pending_fault_, for the first Step to report. Called
  /// with pending_fault_ cleared, events_ zeroed and noise_rng_ seeded.
  virtual void LoadEpisode(uint64_t seed) = 0;

  /// Advances SUMO by one environment step under `action` (clipped to the spec's bounds);
  /// returns the fault that ends the episode, or nullptr. Not called once a fault is pending.
  virtual const char* Simulate(std::span<const double> action) = 0;

  /// The reward of the step just simulated; called only when it was sound.
  virtual double Reward() const = 0;

  /// What a task updates after the reward and before info and observation (the highway's
  /// slots). `faulted`: the step ended the episode with a fault.
  virtual void AfterStep(bool faulted) { (void)faulted; }

  /// Every vehicle's speed on the road now, the episode's first speed sample.
  virtual std::span<const double> road_speeds() const = 0;

  /// Writes info_ from the current state.
  virtual void FillInfo() = 0;

  /// Writes the worker observation (its size already checked).
  virtual void FillObservation(Observation* obs) const = 0;

  /// Appends the task's own facts (", ring 250 m") to the line that reports a fault.
  virtual void DescribeFault(std::ostream& out) const { (void)out; }

  /// The private directory the task's network files go to; removed at destruction.
  const std::string& work_dir() const { return dir_.path(); }

  /// SUMO's log file in that directory (CommonSumoArgs' `log_path`).
  const std::string& log_path() const { return log_path_; }

  /// Takes the process's libsumo simulation over and loads one with the `sumo` arguments `args`.
  void LoadSumo(const std::vector<std::string>& args) { session_.Load(args); }

  /// Starts the episode's space-time record as `recording` says, with room for
  /// `expected_samples`: from now when it includes the warm-up, else from the episode's start.
  void StartRecord(SpaceTimeRecording recording, size_t expected_samples);

  /// Whether Record keeps samples now.
  bool recording() const { return record_now_; }

  /// Appends one sample to the space-time record.
  void Record(const SpaceTimeSample& sample) { recorder_.Add(sample); }

  /// Checks a step of SUMO just taken for teleports and collisions, counting both in events_;
  /// returns "teleport" or "collision", or nullptr.
  const char* CountTeleportsAndCollisions();

  /// The fault for SUMO error `e` met while stepping: "vehicle_lost" when SUMO no longer holds
  /// `vehicles_expected` vehicles (the call on the vanished one failed), else "simulator_error".
  /// Reports the error on stderr.
  const char* SumoErrorFault(const std::exception& e, int vehicles_expected) const;

  /// Names the info values (spec_.info_names) and sizes info_: the speed values, the task's
  /// `before_events`, the event counters, then the task's `after_events`.
  void LayOutInfo(const std::vector<std::string>& before_events,
                  const std::vector<std::string>& after_events);

  /// Writes the values LayOutInfo put there for the base: the speed values and the event counters.
  void FillSharedInfo();

  EnvSpec spec_;                         ///< fixed facts; the task's constructor fills them
  std::vector<double> info_;             ///< values named by spec_.info_names
  double time_s_ = 0.0;                  ///< SUMO's clock at the last step
  Rng noise_rng_;                        ///< the human drivers' noise: stream 1 of the seed
  const char* pending_fault_ = nullptr;  ///< a fault that ended the episode (or its warm-up)
  internal::SpeedStats step_speeds_;     ///< every vehicle in the last SUMO step
  internal::SpeedStats episode_speeds_;  ///< every vehicle-step of the episode, warm-up not
  internal::EventCounters events_;       ///< the episode's (teleports and collisions: warm-up too)

 private:
  // @throws cher::Error naming the sizes when `obs` cannot take the worker observation
  void CheckObservation(const Observation* obs) const;

  // writes the space-time record once per episode, when one is due
  void FinishEpisode();

  internal::TempDir dir_;  // before session_: the simulation closes before its log's directory goes
  internal::SumoSession session_;
  std::string log_path_;
  SpaceTimeRecording recording_;          // as the last StartRecord said
  int events_info_at_ = kSpeedInfoCount;  // where the event counters stand in info_
  std::string space_time_path_;
  SpaceTimeRecorder recorder_;
  bool record_now_ = false;
  bool record_written_ = false;
  std::vector<double> clipped_action_;
  int episode_step_ = 0;
  bool episode_live_ = false;
  int64_t clipped_actions_ = 0;
  int64_t simulator_faults_ = 0;
};

}  // namespace cher::envs::traffic
