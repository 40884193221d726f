cher_add_test(bench_runs_test SOURCES bench_runs_test.cc LIBS cher::bench_runs)
