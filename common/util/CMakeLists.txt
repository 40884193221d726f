configure_file(build_info.h.in ${CMAKE_BINARY_DIR}/include/cher/build_info.h @ONLY)
cher_add_library(util SOURCES rng.cc process.cc crc32c.cc dir_lock.cc checked_file.cc
                 atomic_file.cc thread_pool.cc csv.cc run_program.cc supervisor.cc
                 PUBLIC_DEPS Threads::Threads)
