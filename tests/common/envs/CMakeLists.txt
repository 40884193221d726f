# The shared conformance suite, as a library every environment's test links.
add_library(cher_envs_conformance STATIC conformance.cc)
target_include_directories(cher_envs_conformance PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(cher_envs_conformance PUBLIC cher::envs_core cher::util GTest::gtest)

cher_add_test(envs_registry_test SOURCES registry_test.cc LIBS cher::envs)

add_subdirectory(mujoco)
