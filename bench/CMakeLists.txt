# cher-bench: one executable, one file per suite (bench/<name>_suite.cc, listed in suites.h).
cher_add_library(bench_row SOURCES bench_row.cc)
# child processes and training runs of the multi-process suites (tested in tests/bench)
cher_add_library(bench_runs SOURCES bench_runs.cc child_process.cc
  PUBLIC_DEPS cher::util PRIVATE_DEPS cher::coordinator)
add_executable(cher-bench main.cc nn_suite.cc learner_suite.cc mujoco_suite.cc traffic_suite.cc
  transport_suite.cc codec_suite.cc e2e_suite.cc ant_maze_messages.cc)
target_link_libraries(cher-bench PRIVATE cher::bench_row cher::bench_runs cher::nn cher::rl cher::support
  cher::util cher::envs cher::envs_mujoco cher::envs_mujoco_render cher::envs_traffic cher::sumo mujoco::mujoco
  cher::config cher::transport cher::lcmtypes cher::learner_core_process cher::coordinator)
# the Ring Road's reference policies on a run's evaluation episodes (docs/RESULTS.md)
add_executable(cher-ring-baselines ring_baselines_main.cc)
target_link_libraries(cher-ring-baselines PRIVATE cher::envs_traffic cher::rl cher::util
  CLI11::CLI11)
