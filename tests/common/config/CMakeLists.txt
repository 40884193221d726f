cher_add_test(config_test SOURCES run_config_test.cc learner_memory_test.cc
  LIBS cher::config cher::support)
target_compile_definitions(config_test PRIVATE CHER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
