# Debian's mujoco 2.2.2 package exports /usr/include/libqhull_r/ as an include directory, which
# nothing installs (libqhull-r-dev is not a dependency); CMake refuses to generate with a missing
# path, so only the directories that exist are kept.
get_target_property(cher_mujoco_includes mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
set(cher_mujoco_existing "")
foreach(dir IN LISTS cher_mujoco_includes)
  if(EXISTS "${dir}")
    list(APPEND cher_mujoco_existing "${dir}")
  endif()
endforeach()
set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${cher_mujoco_existing}")

# The MuJoCo tasks (point-maze, ant-maze, ant-four-rooms, ant-gather; visual-ant-maze is below).
# MuJoCo is a private dependency: no public header of this library includes it.
cher_add_library(envs_mujoco
  SOURCES
    action_clip.cc
    ant_env.cc
    maze_layout.cc
    model_xml.cc
    mujoco_environment.cc
    mujoco_envs.cc
    mujoco_sim.cc
    point_maze_env.cc
    raw_stepper.cc
    step_replay.cc
  PUBLIC_DEPS cher::envs_core
  PRIVATE_DEPS cher::util mujoco::mujoco)

# MuJoCo's renderer on an off-screen Mesa context, for videos and for the one task that sees images
# (visual-ant-maze): apart, so that what needs neither (the simulator tests, the layout plot) does
# not link GL.
cher_add_library(envs_mujoco_render SOURCES renderer.cc visual_ant_maze_env.cc
  PUBLIC_DEPS cher::envs_mujoco
  PRIVATE_DEPS cher::util mujoco::mujoco cher::osmesa)

# Draws a layout for docs/ENVIRONMENTS.md: cher-env-plot NAME OUT.png | gnuplot
add_executable(cher-env-plot layout_plot_main.cc)
target_link_libraries(cher-env-plot PRIVATE cher::envs cher::envs_mujoco mujoco::mujoco)
