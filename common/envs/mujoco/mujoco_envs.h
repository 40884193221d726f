#pragma once
/// @file
/// The MuJoCo environments, for the registry. No MuJoCo type appears here.

#include <memory>
#include <string>

#include "common/envs/env.h"

namespace cher::envs {
/// Point Maze ("point-maze").
std::unique_ptr<Environment> MakePointMaze(const EnvOptions& options);

/// Ant Maze ("ant-maze").
std::unique_ptr<Environment> MakeAntMaze(const EnvOptions& options);

/// Ant Four Rooms ("ant-four-rooms").
std::unique_ptr<Environment> MakeAntFourRooms(const EnvOptions& options);

/// Ant Gather ("ant-gather").
std::unique_ptr<Environment> MakeAntGather(const EnvOptions& options);

/// Visual Ant Maze ("visual-ant-maze"). Defined with the task in visual_ant_maze_env.cc, in
/// cher::envs_mujoco_render: it draws with OSMesa, which cher::envs_mujoco does not link.
std::unique_ptr<Environment> MakeVisualAntMaze(const EnvOptions& options);

}  // namespace cher::envs
