#include "common/envs/mujoco/mujoco_envs.h"

#include "common/envs/mujoco/ant_env.h"
#include "common/envs/mujoco/point_maze_env.h"

namespace cher::envs {

std::unique_ptr<Environment> MakePointMaze(const EnvOptions& options) {
  return std::make_unique<PointMazeEnv>(options);
}

std::unique_ptr<Environment> MakeAntMaze(const EnvOptions& options) {
  return std::make_unique<AntEnv>(AntTask::kMaze, options);
}

std::unique_ptr<Environment> MakeAntFourRooms(const EnvOptions& options) {
  return std::make_unique<AntEnv>(AntTask::kFourRooms, options);
}

std::unique_ptr<Environment> MakeAntGather(const EnvOptions& options) {
  return std::make_unique<AntEnv>(AntTask::kGather, options);
}

}  // namespace cher::envs
