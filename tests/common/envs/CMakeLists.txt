# The shared environment conformance suite, and each task family's tests.
cher_add_library(envs_conformance SOURCES conformance.cc
                 PUBLIC_DEPS cher::envs_core cher::util GTest::gtest)
add_subdirectory(traffic)
