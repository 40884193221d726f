#pragma once
/// @file
/// Records every vehicle's (time, position, speed) over an episode and writes it as CSV, the
/// input of plot_space_time.gp (position against time, coloured by speed).

#include <cstdint>
#include <string>
#include <vector>

namespace cher::envs::traffic {

/// One vehicle at one instant.
struct SpaceTimeSample {
  double time_s = 0.0;      ///< simulation time since the episode's network was loaded
  int32_t vehicle = 0;      ///< the environment's vehicle index
  double position_m = 0.0;  ///< distance along the road (ring coordinate on the ring)
  double speed_mps = 0.0;
  bool controlled = false;  ///< driven by the policy (or eligible to be, on the highway)
};

/// A buffer of samples, reserved once per episode so that recording allocates nothing per step
/// while the reserve lasts.
class SpaceTimeRecorder {
 public:
  /// Empties the buffer and reserves room for `expected_samples`.
  void Start(size_t expected_samples);

  /// Appends one sample.
  void Add(const SpaceTimeSample& sample) { samples_.push_back(sample); }

  /// The samples recorded since Start().
  const std::vector<SpaceTimeSample>& samples() const { return samples_; }

  /// Writes the samples to `path` as CSV with the header
  /// `time_s,vehicle,position_m,speed_mps,controlled`. @throws cher::Error when it cannot.
  void WriteCsv(const std::string& path) const;

 private:
  std::vector<SpaceTimeSample> samples_;
};

}  // namespace cher::envs::traffic
