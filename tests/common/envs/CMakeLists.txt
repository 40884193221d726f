# The shared environment conformance suite, and each task family's tests.
cher_add_library(envs_conformance SOURCES conformance.cc
                 PUBLIC_DEPS cher::envs_core cher::util GTest::gtest)

cher_add_test(envs_registry_test SOURCES registry_test.cc LIBS cher::envs)

add_subdirectory(mujoco)
add_subdirectory(traffic)
