# Multi-process integration tests: real binaries, real LCM inside a private network namespace
# (tests/netns_run.sh runs both the test discovery and every test there).
cher_add_test(runtime_test SOURCES runtime_test.cc test_run.cc
  LIBS cher::config cher::envs cher::transport SERIAL TIMEOUT 300
  EMULATOR ${CMAKE_SOURCE_DIR}/tests/netns_run.sh)
target_compile_definitions(runtime_test PRIVATE CHER_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(runtime_test cher-learner cher-actor)

# cher-inspect and cher-learner --replay against a real logged run.
cher_add_test(inspect_test SOURCES inspect_test.cc test_run.cc
  LIBS cher::config cher::envs cher::transport nlohmann_json::nlohmann_json SERIAL TIMEOUT 180
  EMULATOR ${CMAKE_SOURCE_DIR}/tests/netns_run.sh)
target_compile_definitions(inspect_test PRIVATE CHER_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(inspect_test cher-learner cher-actor cher-inspect)

# Fault injection: kills, a second writer, bit flips (docs/RELIABILITY.md).
cher_add_test(durability_test SOURCES durability_test.cc test_run.cc
  LIBS cher::config cher::envs cher::transport nlohmann_json::nlohmann_json SERIAL TIMEOUT 400
  EMULATOR ${CMAKE_SOURCE_DIR}/tests/netns_run.sh)
target_compile_definitions(durability_test PRIVATE CHER_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  CHER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(durability_test cher-learner cher-actor cher-inspect cher-coordinator)

# cher-actor --trace and the report's trajectory figures (no LCM: a checkpoint written here).
cher_add_test(trace_test SOURCES trace_test.cc test_run.cc user_paths_test.cc
  LIBS cher::config cher::envs cher::rl cher::transport nlohmann_json::nlohmann_json TIMEOUT 180)
target_compile_definitions(trace_test PRIVATE CHER_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(trace_test cher-actor cher-coordinator cher-inspect)

# Network faults injected with nftables in the test's namespace: refused sends (docs/RELIABILITY.md).
cher_add_test(network_fault_test SOURCES network_fault_test.cc test_run.cc
  ../common/transport/private_network.cc
  LIBS cher::config cher::envs cher::transport SERIAL TIMEOUT 300
  EMULATOR ${CMAKE_SOURCE_DIR}/tests/netns_run.sh)
target_compile_definitions(network_fault_test PRIVATE CHER_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(network_fault_test cher-learner cher-actor)

# A run over hosts (docs/CLUSTER.md, ttl=1): tests/net_hosts.sh builds a LAN of network
# namespaces around the test (discovery included) and names its hosts in the environment.
cher_add_test(multi_host_test SOURCES multi_host_test.cc test_run.cc
  LIBS cher::config cher::envs cher::transport SERIAL TIMEOUT 300
  EMULATOR ${CMAKE_SOURCE_DIR}/tests/net_hosts.sh --allow-no-hosts --timeout 280 --)
target_compile_definitions(multi_host_test PRIVATE CHER_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(multi_host_test cher-learner cher-actor)
