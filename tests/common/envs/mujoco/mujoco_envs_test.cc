// Tests common/envs/mujoco/mujoco_envs.cc: the factories build their tasks.
#include "common/envs/mujoco/mujoco_envs.h"

#include <gtest/gtest.h>

namespace cher::envs {
namespace {

TEST(MujocoEnvsTest, FactoriesBuildTheirTasks) {
  EXPECT_EQ(MakePointMaze({})->spec().name, "point-maze");
  EXPECT_EQ(MakeAntMaze({})->spec().name, "ant-maze");
  EXPECT_EQ(MakeAntFourRooms({})->spec().name, "ant-four-rooms");
  EXPECT_EQ(MakeAntGather({})->spec().name, "ant-gather");
}

}  // namespace
}  // namespace cher::envs
