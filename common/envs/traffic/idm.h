#pragma once
/// @file
/// The Intelligent Driver Model that every human-driven vehicle follows, computed by cher itself
/// (not by SUMO's car-following model) so that the paper's Gaussian acceleration noise can be
/// added; see docs/ENVIRONMENTS.md (traffic tasks).

#include <algorithm>
#include <cmath>

namespace cher::envs::traffic {

/// IDM parameters (DESIGN.md §7), SI units.
struct IdmParams {
  double desired_speed_mps = 30.0;  ///< v0
  double time_headway_s = 1.0;      ///< T
  double max_accel_mps2 = 1.3;      ///< a
  double comfort_decel_mps2 = 2.0;  ///< b
  double exponent = 4.0;            ///< δ
  double min_gap_m = 2.0;           ///< s0
};

/// The IDM acceleration of a vehicle at `speed_mps` whose leader drives at `leader_speed_mps`,
/// `gap_m` ahead (bumper to bumper), on a road whose speed limit is `limit_mps`.
inline double IdmAcceleration(const IdmParams& p, double speed_mps, double leader_speed_mps,
                              double gap_m, double limit_mps) {
  const double v0 = std::min(p.desired_speed_mps, limit_mps);
  const double dynamic_gap =
      speed_mps * p.time_headway_s + speed_mps * (speed_mps - leader_speed_mps) /
                                         (2.0 * std::sqrt(p.max_accel_mps2 * p.comfort_decel_mps2));
  const double desired_gap = p.min_gap_m + std::max(0.0, dynamic_gap);
  // a gap at or below zero would divide by zero; 1 mm stands for "touching" (as Flow does)
  const double gap = std::max(gap_m, 1e-3);
  const double ratio = desired_gap / gap;
  return p.max_accel_mps2 * (1.0 - std::pow(speed_mps / v0, p.exponent) - ratio * ratio);
}

}  // namespace cher::envs::traffic
