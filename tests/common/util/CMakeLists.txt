cher_add_test(util_test SOURCES rng_test.cc crc32c_test.cc dir_lock_test.cc checked_file_test.cc
  csv_test.cc run_program_test.cc process_test.cc
  LIBS cher::util)
