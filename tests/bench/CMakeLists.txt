cher_add_test(bench_runs_test SOURCES bench_runs_test.cc LIBS cher::bench_runs)
cher_add_test(bench_row_test SOURCES bench_row_test.cc LIBS cher::bench_row)
