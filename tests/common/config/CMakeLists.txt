cher_add_test(config_test SOURCES run_config_test.cc LIBS cher::config cher::support)
