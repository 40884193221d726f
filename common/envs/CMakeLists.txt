# The environment interface (header only, no simulator), the task families, and the registry.
add_library(cher_envs_core INTERFACE)
add_library(cher::envs_core ALIAS cher_envs_core)
target_include_directories(cher_envs_core INTERFACE ${CMAKE_SOURCE_DIR})

add_subdirectory(traffic)

cher_add_library(envs SOURCES registry.cc PUBLIC_DEPS cher::envs_core
                 PRIVATE_DEPS cher::util cher::envs_traffic)
