# The coordinator's tests. fake_runtime stands in for cher-learner / cher-actor (same command-line
# and file contract) so supervision and sweeps run real processes; e2e_test uses the real runtime
# and skips, saying so, while it is not built.
add_executable(fake_runtime fake_runtime.cc)
target_link_libraries(fake_runtime PRIVATE cher::config cher::util)
set_target_properties(fake_runtime PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

set(coordinator_test_defs
  CHER_SOURCE_DIR="${CMAKE_SOURCE_DIR}" CHER_BINARY_DIR="${CMAKE_BINARY_DIR}"
  CHER_FAKE_RUNTIME="$<TARGET_FILE:fake_runtime>"
  CHER_COORDINATOR="$<TARGET_FILE:cher-coordinator>")

cher_add_test(coordinator_test
  SOURCES port_lock_test.cc run_setup_test.cc supervisor_test.cc
          report_test.cc paper_settings_test.cc statistics_test.cc ledger_test.cc run_files_damage_test.cc
          divergence_test.cc status_test.cc
  LIBS cher::coordinator cher::support nlohmann_json::nlohmann_json)
cher_add_test(coordinator_process_test
  SOURCES train_test.cc sweep_test.cc hangup_test.cc
  LIBS cher::coordinator cher::support nlohmann_json::nlohmann_json TIMEOUT 60)
cher_add_test(coordinator_cli_test SOURCES cli_test.cc LIBS cher::support)
cher_add_test(coordinator_e2e_test SOURCES e2e_test.cc evidence_test.cc
  LIBS cher::coordinator cher::support nlohmann_json::nlohmann_json SERIAL TIMEOUT 600)
foreach(t coordinator_test coordinator_process_test coordinator_cli_test coordinator_e2e_test)
  target_compile_definitions(${t} PRIVATE ${coordinator_test_defs})
  add_dependencies(${t} fake_runtime cher-coordinator)
endforeach()

# `cher-coordinator actors` beside a real learner, in a private network namespace (netns_run.sh
# runs the test discovery and every test there).
cher_add_test(actor_host_test SOURCES actor_host_test.cc ../integration/test_run.cc
  LIBS cher::coordinator cher::config cher::envs cher::util SERIAL TIMEOUT 180
  EMULATOR ${CMAKE_SOURCE_DIR}/tests/netns_run.sh)
target_compile_definitions(actor_host_test PRIVATE CHER_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(actor_host_test cher-coordinator cher-learner cher-actor)
