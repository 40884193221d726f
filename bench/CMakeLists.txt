# cher-bench: one executable, one file per suite (bench/<name>_suite.cc, listed in suites.h).
cher_add_library(bench_row SOURCES bench_row.cc)
# child processes and training runs of the multi-process suites (tested in tests/bench)
cher_add_library(bench_runs SOURCES bench_runs.cc child_process.cc
  PUBLIC_DEPS cher::util PRIVATE_DEPS cher::coordinator)
add_executable(cher-bench main.cc nn_suite.cc learner_suite.cc precision_suite.cc mujoco_suite.cc
  traffic_suite.cc transport_suite.cc lan_suite.cc codec_suite.cc e2e_suite.cc
  ant_maze_messages.cc chunk_traffic.cc weights_receiver.cc peak_loops.cc)
target_link_libraries(cher-bench PRIVATE cher::bench_row cher::bench_runs cher::nn cher::rl cher::support
  cher::util cher::envs cher::envs_mujoco cher::envs_mujoco_render cher::envs_traffic cher::sumo mujoco::mujoco
  cher::config cher::transport cher::lcmtypes cher::learner_core_process cher::coordinator)
# The nn suite's AVX-512 peak loops (fp32 FMA and bf16 dot products), compiled alone for
# x86-64-v4 with AVX512_BF16 where the compiler takes it, as common/nn's kernels_bf16.cc is
# (GCC 12's false -Wmaybe-uninitialized in its AVX-512 intrinsics is off there too); nn_suite.cc
# calls them only on a CPU that runs them.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag("-march=x86-64-v4 -mavx512bf16" CHER_COMPILER_HAS_AVX512BF16)
if(NOT CHER_ARCH STREQUAL "portable" AND CHER_COMPILER_HAS_AVX512BF16)
  add_library(cher_bench_peak_avx512 OBJECT peak_loops_avx512.cc)
  target_include_directories(cher_bench_peak_avx512 PRIVATE ${CMAKE_SOURCE_DIR})
  target_compile_options(cher_bench_peak_avx512 PRIVATE -march=x86-64-v4 -mavx512bf16
    -Wno-maybe-uninitialized)
  target_sources(cher-bench PRIVATE $<TARGET_OBJECTS:cher_bench_peak_avx512>)
  target_compile_definitions(cher-bench PRIVATE CHER_BENCH_PEAK_AVX512=1)
endif()
# the traffic tasks' reference policies on a run's evaluation episodes (docs/RESULTS.md)
add_executable(cher-traffic-baselines traffic_baselines_main.cc)
target_link_libraries(cher-traffic-baselines PRIVATE cher::envs cher::envs_traffic cher::rl cher::util
  CLI11::CLI11)
