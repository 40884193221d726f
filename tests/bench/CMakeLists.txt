cher_add_test(bench_runs_test SOURCES bench_runs_test.cc LIBS cher::bench_runs)
cher_add_test(bench_row_test SOURCES bench_row_test.cc LIBS cher::bench_row)

# bench/perf_table.py: the command on fixture CSVs, and docs/PERFORMANCE.md's table against the
# CSVs committed in bench/results/ (exit 77, a skip, while that folder holds none)
add_test(NAME perf_table_test
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/perf_table_test.py)
add_test(NAME perf_table_doc_test
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/bench/perf_table.py --check)
set_tests_properties(perf_table_test perf_table_doc_test PROPERTIES TIMEOUT 60 LABELS perf_table)
set_tests_properties(perf_table_doc_test PROPERTIES SKIP_RETURN_CODE 77)
