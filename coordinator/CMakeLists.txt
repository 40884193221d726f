# cher-coordinator: runs, sweeps, supervision, results, reports. The library holds everything but
# main(), so the tests drive the same code.
cher_add_library(coordinator
  SOURCES port_lock.cc run_files.cc run_setup.cc report.cc train.cc
          sweep.cc sweep_run.cc status.cc statistics.cc trajectory_figures.cc evaluate.cc
          run_seal.cc report_tables.cc ledger.cc divergence.cc run_children.cc run_listener.cc
          actor_host.cc
  PUBLIC_DEPS cher::config
  PRIVATE_DEPS cher::envs cher::util cher::transport tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)

add_executable(cher-coordinator main.cc)
target_link_libraries(cher-coordinator PRIVATE cher::coordinator cher::envs CLI11::CLI11)
