cher_add_library(nn SOURCES mlp.cc adam.cc kernels.cc kernels_x86.cc serialize.cc
  PUBLIC_DEPS Eigen3::Eigen cher::util)
# errno is never read in cher; without it the compiler vectorises sqrt in Adam's loop
target_compile_options(cher_nn PRIVATE -fno-math-errno)
# single-threaded by design (the learner runs one update at a time per core); keeps Eigen from
# using OpenMP even if a consumer turns it on
target_compile_definitions(cher_nn PUBLIC EIGEN_DONT_PARALLELIZE)
