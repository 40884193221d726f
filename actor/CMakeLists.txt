# cher-actor: one simulator, the acting policy, LCM publishing.
cher_add_library(actor_process SOURCES actor_process.cc checkpointed_policy.cc trace.cc video.cc
          final_eval.cc
  PUBLIC_DEPS cher::config cher::transport cher::rl cher::envs
  PRIVATE_DEPS nlohmann_json::nlohmann_json cher::envs_mujoco_render)
add_executable(cher-actor main.cc)
target_link_libraries(cher-actor PRIVATE cher::actor_process CLI11::CLI11)
