cher_add_library(nn SOURCES mlp.cc conv.cc adam.cc kernels.cc kernels_x86.cc pipeline.cc serialize.cc
  PUBLIC_DEPS Eigen3::Eigen cher::util)
# errno is never read in cher; without it the compiler vectorises sqrt in Adam's loop
target_compile_options(cher_nn PRIVATE -fno-math-errno)
# single-threaded by design (the learner runs one update at a time per core); keeps Eigen from
# using OpenMP even if a consumer turns it on
target_compile_definitions(cher_nn PUBLIC EIGEN_DONT_PARALLELIZE)

# The default build (x86-64-v3) holds the x86 kernels twice: as built, and for x86-64-v4
# (AVX-512), which kernels.cc uses at run time on CPUs that have it. Other builds hold one set:
# -march=native compiles the host's widest into the first copy already.
if(CHER_ARCH STREQUAL "x86-64-v3")
  add_library(cher_nn_avx512 OBJECT kernels_x86.cc)
  target_include_directories(cher_nn_avx512 PRIVATE ${CMAKE_SOURCE_DIR})
  # the last -march on the command line wins over the build's
  target_compile_options(cher_nn_avx512 PRIVATE -march=x86-64-v4 -fno-math-errno)
  target_compile_definitions(cher_nn_avx512 PRIVATE CHER_NN_KERNEL_SET=avx512)
  target_sources(cher_nn PRIVATE $<TARGET_OBJECTS:cher_nn_avx512>)
  target_compile_definitions(cher_nn PRIVATE CHER_NN_DISPATCH_AVX512=1)
endif()
