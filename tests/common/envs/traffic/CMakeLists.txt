# libsumo runs one simulation per process; ctest runs every TEST in its own process.
cher_add_test(envs_traffic_ring_test SOURCES ring_road_env_test.cc
              LIBS cher::envs_traffic cher::envs_conformance cher::sumo)
cher_add_test(envs_traffic_highway_test SOURCES highway_env_test.cc
              LIBS cher::envs_traffic cher::envs_conformance)
cher_add_test(envs_traffic_sumo_session_test SOURCES sumo_session_test.cc
              LIBS cher::envs_traffic cher::envs)
