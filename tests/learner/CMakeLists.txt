# The learner's run files and parts, without starting a process.
cher_add_test(learner_run_files_test SOURCES run_files_test.cc LIBS cher::learner_core_process cher::envs)
cher_add_test(learner_journal_test SOURCES journal_test.cc LIBS cher::learner_core_process)
cher_add_test(learner_recorder_test SOURCES recorder_test.cc
  LIBS cher::learner_core_process cher::support)
cher_add_test(learner_actor_table_test SOURCES actor_table_test.cc
  LIBS cher::learner_core_process cher::support)
# a learner and its actors in one process over memq://
cher_add_test(learner_in_process_test SOURCES in_process_run_test.cc
  LIBS cher::learner_core_process cher::actor_process cher::support cher::envs TIMEOUT 120)
cher_add_test(learner_broadcaster_test SOURCES broadcaster_test.cc
  LIBS cher::learner_core_process cher::support)
cher_add_test(learner_checkpointing_test SOURCES checkpointing_test.cc ../common/rl/test_chunks.cc
  LIBS cher::learner_core_process cher::support)
cher_add_test(learner_eval_schedule_test SOURCES eval_schedule_test.cc
  LIBS cher::learner_core_process)
cher_add_test(learner_inbox_test SOURCES inbox_test.cc LIBS cher::learner_core_process cher::support)
