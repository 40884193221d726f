# Helpers shared by every component's CMakeLists.txt.
include_guard(GLOBAL)
include(GoogleTest)

# cher_component(DIR): adds a component folder and, when present, its tests in tests/DIR.
# A component that has not landed yet (no CMakeLists.txt) is skipped with a status line.
function(cher_component dir)
  if(NOT EXISTS ${CMAKE_SOURCE_DIR}/${dir}/CMakeLists.txt)
    message(STATUS "cher: component ${dir} not present, skipped")
    return()
  endif()
  add_subdirectory(${dir})
  if(EXISTS ${CMAKE_SOURCE_DIR}/tests/${dir}/CMakeLists.txt)
    add_subdirectory(${CMAKE_SOURCE_DIR}/tests/${dir} ${CMAKE_BINARY_DIR}/tests/${dir})
  endif()
endfunction()

# cher_add_library(NAME SOURCES... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...]): a static library
# cher_NAME with the alias cher::NAME, including from the repository root ("common/nn/mlp.h").
function(cher_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(cher_${name} STATIC ${ARG_SOURCES})
  add_library(cher::${name} ALIAS cher_${name})
  target_include_directories(cher_${name} PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/include)
  target_link_libraries(cher_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
endfunction()

# cher_add_test(NAME SOURCES... LIBS ... [SERIAL] [TIMEOUT s] [EMULATOR COMMAND...]): one
# GoogleTest executable whose tests ctest discovers one by one. SERIAL marks multi-process tests
# that must not overlap. EMULATOR runs the discovery and every test under COMMAND (a private
# network namespace: tests/netns_run.sh). It must be given here: gtest_discover_tests reads the
# target's CROSSCOMPILING_EMULATOR when it is called, so one set on the target afterwards is
# silently not used.
function(cher_add_test name)
  cmake_parse_arguments(ARG "SERIAL" "TIMEOUT" "SOURCES;LIBS;EMULATOR" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  if(ARG_EMULATOR)
    set_target_properties(${name} PROPERTIES CROSSCOMPILING_EMULATOR "${ARG_EMULATOR}")
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  set(props TIMEOUT ${ARG_TIMEOUT} LABELS ${name})
  if(ARG_SERIAL)
    list(APPEND props RUN_SERIAL TRUE)
  endif()
  # listing a test binary's cases takes a second alone, but minutes beside a training campaign
  # on 2 cores: a generous limit keeps a loaded machine's build from failing here
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 600 PROPERTIES ${props})
endfunction()
