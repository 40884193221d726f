# cher-learner. Links neither MuJoCo nor SUMO: the task's facts come from the resolved config.
cher_add_library(learner_core_process SOURCES learner_process.cc broadcaster.cc checkpointing.cc recorder.cc inbox.cc actor_table.cc
                 eval_schedule.cc policy_export.cc
                 run_files.cc journal_replay.cc
  PUBLIC_DEPS cher::config cher::transport cher::rl Threads::Threads)
add_executable(cher-learner main.cc)
target_link_libraries(cher-learner PRIVATE cher::learner_core_process CLI11::CLI11)
