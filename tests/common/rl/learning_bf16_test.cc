// The point-task learning tests of learning_test.cc with every network multiplying at bf16
// (bfloat16 operands, fp32 sums; nn.precision = "bf16"): the same seed, steps and bars as at fp32.
#include <gtest/gtest.h>

#include "common/nn/precision.h"
#include "tests/common/rl/test_chunks.h"

namespace cher::rl {
namespace {

class LearningBf16Test : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!nn::Bf16Available()) GTEST_SKIP() << "this CPU or build has no bf16 products";
  }
};

TEST_F(LearningBf16Test, FlatTd3ReachesTargets) {
  EXPECT_GE(testing::TrainOnPointTask(Algo::kTd3, 9000, nn::Precision::kBf16), 0.9);
}

TEST_F(LearningBf16Test, HrlLearns) {
  EXPECT_GE(testing::TrainOnPointTask(Algo::kHrl, 20000, nn::Precision::kBf16), 0.7);
}

TEST_F(LearningBf16Test, CherLearns) {
  EXPECT_GE(testing::TrainOnPointTask(Algo::kCher, 15000, nn::Precision::kBf16), 0.7);
}

}  // namespace
}  // namespace cher::rl
