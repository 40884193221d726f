# Every external dependency, found once here. All come from Debian bookworm packages, which
# deploy/cher installs; nothing is downloaded or vendored.
include_guard(GLOBAL)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(GTest REQUIRED)
# MuJoCo's CMake config calls find_dependency(OpenGL), but libmujoco-dev does not pull in the
# OpenGL development files; found here first so a missing one names the packages to install.
find_package(OpenGL QUIET)
if(NOT OpenGL_FOUND)
  message(FATAL_ERROR "OpenGL development files not found (MuJoCo's CMake config needs them): "
                      "install the Debian packages 'libgl-dev', 'libglx-dev' and 'libopengl-dev' "
                      "(deploy/cher does this when run as root)")
endif()
find_package(mujoco 2.2 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

# LCM: its lcm.pc names glib, which Debian does not pull in, so the library is linked directly.
find_library(CHER_LCM_LIBRARY lcm)
find_path(CHER_LCM_INCLUDE_DIR lcm/lcm-cpp.hpp)
find_program(CHER_LCM_GEN lcm-gen)
if(NOT CHER_LCM_LIBRARY OR NOT CHER_LCM_INCLUDE_DIR OR NOT CHER_LCM_GEN)
  message(FATAL_ERROR "LCM not found: install the Debian packages 'liblcm-dev' and 'liblcm-bin' "
                      "(deploy/cher does this when run as root)")
endif()
add_library(cher_lcm INTERFACE)
target_link_libraries(cher_lcm INTERFACE ${CHER_LCM_LIBRARY})
target_include_directories(cher_lcm INTERFACE ${CHER_LCM_INCLUDE_DIR})
add_library(cher::lcm ALIAS cher_lcm)

# cher_system_library(NAME LIBRARY HEADER MESSAGE): the interface target cher::NAME for a system
# library found by its file and one header, or a fatal error saying which Debian package holds it.
function(cher_system_library name library header message)
  string(TOUPPER "${name}" upper)
  find_library(CHER_${upper}_LIBRARY ${library})
  find_path(CHER_${upper}_INCLUDE_DIR ${header})
  if(NOT CHER_${upper}_LIBRARY OR NOT CHER_${upper}_INCLUDE_DIR)
    message(FATAL_ERROR "${message} (deploy/cher does this when run as root)")
  endif()
  add_library(cher_${name} INTERFACE)
  target_link_libraries(cher_${name} INTERFACE ${CHER_${upper}_LIBRARY})
  target_include_directories(cher_${name} INTERFACE ${CHER_${upper}_INCLUDE_DIR})
  add_library(cher::${name} ALIAS cher_${name})
endfunction()

# libsumo (SUMO's in-process C++ API) from the sumo package.
cher_system_library(sumo sumocpp libsumo/Simulation.h
  "libsumo (libsumocpp.so and /usr/include/libsumo) not found: install the Debian package 'sumo'")

# Java (for the lcm-spy types jar) is optional.
find_package(Java COMPONENTS Development QUIET)

# Headless rendering (the videos of trained policies): Mesa's off-screen GL, no X server, no GPU
cher_system_library(osmesa OSMesa GL/osmesa.h
  "OSMesa not found: install the Debian package 'libosmesa6-dev'")

# python3 runs the benchmark's scripts (bench/*.py) and their tests; Debian's sumo depends on it,
# so deploy/cher's packages bring it.
find_package(Python3 COMPONENTS Interpreter)
if(NOT Python3_Interpreter_FOUND)
  message(FATAL_ERROR "python3 not found: install the Debian package 'python3' "
                      "(deploy/cher does this when run as root)")
endif()
