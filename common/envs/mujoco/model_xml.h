#pragma once
/// @file
/// The MJCF models of our environments, written from DESIGN.md §7 (no model file is copied).

#include <string>
#include <vector>

#include "common/envs/mujoco/maze_layout.h"

namespace cher::envs {

/// The 8-joint quadruped (torso sphere, four two-segment legs with hip and ankle hinges; RK4,
/// timestep 0.02, motors ±30 with gear 1, armature 1, damping 1, torso at height 0.75) on a floor,
/// with `walls` as static boxes of half height `wall_half_height`. Joint order in qpos: root
/// (x, y, z, quaternion w x y z), then hip_1, ankle_1, …, hip_4, ankle_4; actuators likewise.
std::string AntXml(const std::vector<WallBox>& walls, double wall_half_height);

/// A point mass of `radius` moving in the plane on x and y slide joints, driven by velocity
/// servos (ctrl = desired velocity, |ctrl| ≤ `max_speed`) among `walls`; frictionless contacts,
/// no gravity, Euler with timestep `timestep_s`.
std::string PointXml(const std::vector<WallBox>& walls, double radius, double max_speed,
                     double timestep_s);

}  // namespace cher::envs
