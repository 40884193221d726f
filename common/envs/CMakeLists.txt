# The environment interface (header only, no simulator), the task families, and the registry.
add_library(cher_envs_core INTERFACE)
add_library(cher::envs_core ALIAS cher_envs_core)
target_include_directories(cher_envs_core INTERFACE ${CMAKE_SOURCE_DIR})

add_subdirectory(mujoco)
add_subdirectory(traffic)

# The registry links every family, OSMesa included (visual-ant-maze draws its images); the learner
# links none of this (it reads the task from the resolved config).
cher_add_library(envs SOURCES registry.cc PUBLIC_DEPS cher::envs_core
  PRIVATE_DEPS cher::util cher::envs_mujoco cher::envs_mujoco_render cher::envs_traffic)
