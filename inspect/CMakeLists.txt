# cher-inspect: live view, LCM log summaries and exports, parameter hashes. Links neither MuJoCo
# nor SUMO (its `video` runs cher-actor). It reads logs with what the learner's replay uses too,
# from below both: the log reader and the wire-type table (common/transport), the parameter
# hash (common/rl).
cher_add_library(inspect SOURCES log_summary.cc csv_export.cc
                 params.cc live_view.cc action_stats.cc
  PUBLIC_DEPS cher::config cher::transport cher::rl nlohmann_json::nlohmann_json)
add_executable(cher-inspect main.cc)
target_link_libraries(cher-inspect PRIVATE cher::inspect CLI11::CLI11)
# `cher-inspect video` runs cher-actor --video (the simulator and the renderer live there)
add_dependencies(cher-inspect cher-actor)
