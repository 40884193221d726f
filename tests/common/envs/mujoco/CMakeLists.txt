# MuJoCo environment tests; they use test hooks of the concrete classes and, for the simulator
# wrapper, MuJoCo itself.
cher_add_test(envs_mujoco_test
  SOURCES
    ant_env_test.cc
    ant_model_test.cc
    maze_layout_test.cc
    mujoco_envs_test.cc
    mujoco_sim_test.cc
    point_maze_env_test.cc
    raw_stepper_test.cc
    step_replay_test.cc
  LIBS cher::envs_mujoco cher_envs_conformance cher::util mujoco::mujoco)

cher_add_test(envs_render_test SOURCES renderer_test.cc
  LIBS cher::envs_mujoco_render cher::envs_mujoco cher::util)

# Visual Ant Maze: its images (drawn with OSMesa) and the conformance of the task.
cher_add_test(envs_visual_ant_maze_test SOURCES visual_ant_maze_test.cc
  LIBS cher::envs_mujoco_render cher::envs_mujoco cher_envs_conformance cher::util)
