# A run's configuration: TOML in, fully resolved TOML out. Links no simulator.
cher_add_library(config SOURCES run_config.cc run_config_toml.cc toml_text.cc learner_memory.cc
  PUBLIC_DEPS cher::rl cher::envs_core tomlplusplus::tomlplusplus)
