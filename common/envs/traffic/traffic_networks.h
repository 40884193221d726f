#pragma once
/// @file
/// The SUMO networks and additional files of the two traffic tasks, generated with netconvert
/// into an environment's private directory.

#include <string>

namespace cher::envs::traffic::internal {

/// Number of arc edges of the ring ("e0".."e3"), each a quarter of its length.
inline constexpr int kRingEdges = 4;

/// The id of the ring's route that starts on edge "e<edge>".
inline std::string RingRouteId(int edge) {
  std::string id = "r";
  id += std::to_string(edge);
  return id;
}

/// Writes (once per length, in whole centimetres, then reused) the network of a closed single-lane
/// ring of `length_m` into `dir` and returns its path. `netconvert` is the tool's path; its output
/// goes to `log_path`. @pre length_m is a multiple of 4 cm (SUMO stores lengths in cm).
/// @throws cher::Error when netconvert fails.
std::string RingNetwork(const std::string& dir, double length_m, const std::string& netconvert,
                        const std::string& log_path);

/// Writes the ring's additional file (vehicle types, one route "r<i>" starting on each edge "e<i>"
/// and a rerouter on every edge that hands an entering vehicle the route beginning there, so
/// vehicles circle forever) into `dir` and returns its path.
std::string RingAdditional(const std::string& dir);

/// Road layout of the highway (h-baselines' params/highway.py @6d241a2: length 2500, speed_limit
/// 30, a ghost edge of boundary_cell_length 300 at END_SPEED 6).
struct HighwayLayout {
  double highway_length_m = 2500.0;  ///< edge "hw" at the speed limit
  double highway_speed_mps = 30.0;
  double slow_length_m = 300.0;  ///< edge "slow" downstream (Flow's "highway_end"), slow speed
  double slow_speed_mps = 6.0;
};

/// Writes the open highway's network (edges "hw" then "slow") into `dir` and returns its path.
std::string HighwayNetwork(const std::string& dir, const HighwayLayout& layout,
                           const std::string& netconvert, const std::string& log_path);

/// Writes the highway's additional file (vehicle types, route "r" over both edges) into `dir`
/// and returns its path.
std::string HighwayAdditional(const std::string& dir);

}  // namespace cher::envs::traffic::internal
