# cher: Cooperative Hierarchical RL, a distributed actor-learner trainer over LCM.
cmake_minimum_required(VERSION 3.22)
project(cher VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Instruction set. The default targets x86-64-v3 (AVX2 + FMA), which every machine of the last
# decade runs; "native" tunes for the build machine (AVX-512 where present) and "portable" is the
# x86-64 baseline. The choice is compiled into every binary so benchmarks can say which ran.
set(CHER_ARCH "x86-64-v3" CACHE STRING "Instruction set: x86-64-v3, native or portable")
set_property(CACHE CHER_ARCH PROPERTY STRINGS x86-64-v3 native portable)
if(CHER_ARCH STREQUAL "native")
  set(CHER_ARCH_FLAGS -march=native)
elseif(CHER_ARCH STREQUAL "portable")
  set(CHER_ARCH_FLAGS "")
elseif(CHER_ARCH STREQUAL "x86-64-v3")
  set(CHER_ARCH_FLAGS -march=x86-64-v3)
else()
  message(FATAL_ERROR "CHER_ARCH must be x86-64-v3, native or portable, not '${CHER_ARCH}'")
endif()
add_compile_options(-Wall -Wextra -Wpedantic ${CHER_ARCH_FLAGS})
# Eigen's heap arrays start on a cache line (its default is the vector width, 32 bytes with AVX2):
# where the learner's threads split a product or a parameter pass by rows, each thread then owns
# whole lines of a 256-row column instead of sharing one with the other at every column's
# boundary. Set for every target alike: Eigen needs one value across a program.
add_compile_definitions(EIGEN_MAX_ALIGN_BYTES=64)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(CherDependencies)
include(CherHelpers)

enable_testing()

# Components, in dependency order; each has its tests under tests/ mirroring the source tree.
cher_component(common/util)
cher_component(common/messages)
cher_component(lcmtypes)
cher_component(common/nn)
cher_component(common/transport)
cher_component(common/rl)
cher_component(common/config)
cher_component(common/envs)
cher_component(support)
cher_component(actor)
cher_component(inspect)
cher_component(learner)
cher_component(coordinator)
cher_component(bench)

# Multi-process tests of the whole system.
add_subdirectory(tests/integration)
