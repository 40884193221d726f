cher_add_test(util_test SOURCES rng_test.cc LIBS cher::util)
