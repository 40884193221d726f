cher_add_test(nn_test SOURCES mlp_test.cc conv_test.cc adam_test.cc serialize_test.cc kernels_test.cc
  threads_test.cc kernels_bf16_test.cc mlp_bf16_test.cc
  LIBS cher::nn)
# its own executable: it replaces malloc to count every allocation in the process
cher_add_test(nn_no_alloc_test SOURCES no_alloc_test.cc LIBS cher::nn)
# its own executable: it sets CHER_NN_KERNELS before the kernels are first chosen
cher_add_test(nn_bf16_unavailable_test SOURCES bf16_unavailable_test.cc LIBS cher::nn)
# GCC 12 warns falsely inside its own AVX-512 intrinsics headers when Eigen's double products
# (the test's reference) are built with -march=native
target_compile_options(nn_test PRIVATE -Wno-maybe-uninitialized)
