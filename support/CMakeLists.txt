# What the tests and benchmarks run training through without processes: the analytic point task,
# the in-process driver (the actor's acting loop and the learner core in one process), and one
# memq:// LCM shared by a learner and its actors in one process.
cher_add_library(support SOURCES point_task.cc inprocess_driver.cc memq_bus.cc
  PUBLIC_DEPS cher::rl cher::envs_core cher::transport Threads::Threads)
