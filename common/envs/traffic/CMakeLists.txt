# Ring Road and Highway on SUMO, stepped in-process through libsumo. SUMO stays a private
# dependency: no public header here includes libsumo.
cher_add_library(envs_traffic
  SOURCES sumo_session.cc traffic_networks.cc space_time_recorder.cc traffic_environment.cc
          ring_road_env.cc highway_env.cc
  PUBLIC_DEPS cher::envs_core cher::util
  PRIVATE_DEPS cher::sumo)
