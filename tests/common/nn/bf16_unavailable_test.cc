// Tests that Precision::kBf16 is refused, naming the CPU flag it needs, where the bf16 products
// cannot run: simulated with CHER_NN_KERNELS=avx2, which rules the AVX-512 kernels out. Its own
// executable: the kernels are chosen once per process, on first use, and the other nn tests'
// binary uses them while its tests are being listed.
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "common/nn/mlp.h"
#include "common/nn/precision.h"
#include "common/util/check.h"

namespace cher::nn {
namespace {

TEST(Bf16UnavailableTest, AskingForBf16WhereItCannotRunNamesTheCpuFlag) {
  // before anything in this process has chosen the kernels
  ASSERT_EQ(setenv("CHER_NN_KERNELS", "avx2", 1), 0);
  EXPECT_FALSE(Bf16Available());
  MlpShape shape;
  shape.input_dim = 3;
  shape.hidden = {4};
  shape.output_dim = 1;
  Mlp net(shape);
  try {
    net.SetPrecision(Precision::kBf16);
    ADD_FAILURE() << "bf16 was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("avx512_bf16"), std::string::npos) << e.what();
  }
  EXPECT_EQ(net.precision(), Precision::kFp32);
  // float still runs
  net.SetPrecision(Precision::kFp32);
  EXPECT_EQ(net.Forward(Matrix::Ones(3, 2)).cols(), 2);
}

}  // namespace
}  // namespace cher::nn
