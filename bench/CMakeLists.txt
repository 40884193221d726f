# cher-bench: one executable, one file per suite (bench/<name>_suite.cc, listed in suites.h).
cher_add_library(bench_row SOURCES bench_row.cc)
add_executable(cher-bench main.cc nn_suite.cc learner_suite.cc mujoco_suite.cc traffic_suite.cc)
target_link_libraries(cher-bench PRIVATE cher::bench_row cher::nn cher::rl cher::util
  cher::envs cher::envs_mujoco cher::envs_traffic cher::sumo mujoco::mujoco)
