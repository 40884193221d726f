cher_add_library(nn SOURCES mlp.cc conv.cc adam.cc kernels.cc kernels_x86.cc kernels_patches_x86.cc
  pipeline.cc precision.cc serialize.cc PUBLIC_DEPS Eigen3::Eigen cher::util)
# errno is never read in cher; without it the compiler vectorises sqrt in Adam's loop
target_compile_options(cher_nn PRIVATE -fno-math-errno)
# single-threaded by design (the learner runs one update at a time per core); keeps Eigen from
# using OpenMP even if a consumer turns it on
target_compile_definitions(cher_nn PUBLIC EIGEN_DONT_PARALLELIZE)

# The default build (x86-64-v3) holds the x86 kernels (kernels_x86.cc, kernels_patches_x86.cc)
# twice: as built, and for x86-64-v4 (AVX-512), which kernels.cc uses at run time on CPUs that
# have it. Other builds hold one set: -march=native compiles the host's widest into the first
# copy already.
if(CHER_ARCH STREQUAL "x86-64-v3")
  add_library(cher_nn_avx512 OBJECT kernels_x86.cc kernels_patches_x86.cc)
  target_include_directories(cher_nn_avx512 PRIVATE ${CMAKE_SOURCE_DIR})
  # the last -march on the command line wins over the build's
  target_compile_options(cher_nn_avx512 PRIVATE -march=x86-64-v4 -fno-math-errno)
  target_compile_definitions(cher_nn_avx512 PRIVATE CHER_NN_KERNEL_SET=avx512)
  target_sources(cher_nn PRIVATE $<TARGET_OBJECTS:cher_nn_avx512>)
  target_compile_definitions(cher_nn PRIVATE CHER_NN_DISPATCH_AVX512=1)
endif()

# x86 builds hold the bfloat16 products (kernels_bf16.cc) too, compiled alone for AVX-512 with
# AVX512_BF16; kernels.cc uses them only on CPUs that have both (Precision::kBf16).
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag("-march=x86-64-v4 -mavx512bf16" CHER_COMPILER_HAS_AVX512BF16)
if(NOT CHER_ARCH STREQUAL "portable" AND CHER_COMPILER_HAS_AVX512BF16)
  add_library(cher_nn_bf16 OBJECT kernels_bf16.cc)
  target_include_directories(cher_nn_bf16 PRIVATE ${CMAKE_SOURCE_DIR})
  # after the build's -march, so these win
  # GCC 12 warns falsely (-Wmaybe-uninitialized) inside its own AVX-512 unpack intrinsics, whose
  # results start from _mm512_undefined_epi32
  target_compile_options(cher_nn_bf16 PRIVATE -march=x86-64-v4 -mavx512bf16 -fno-math-errno
    -Wno-maybe-uninitialized)
  target_sources(cher_nn PRIVATE $<TARGET_OBJECTS:cher_nn_bf16>)
  target_compile_definitions(cher_nn PRIVATE CHER_NN_DISPATCH_BF16=1)
endif()
