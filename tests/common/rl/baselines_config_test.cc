// Tests the baselines' configuration: rl::ParseAlgo and RlConfig::Validate (common/rl/config.cc)
// and their [algo] keys in common/config/run_config.cc.
#include <gtest/gtest.h>

#include "common/config/run_config.h"
#include "common/rl/config.h"

namespace cher::rl {
namespace {

TEST(BaselinesConfigTest, AlgorithmsParseAndName) {
  for (const char* name : {"td3", "hrl", "cher", "hiro", "hac"}) {
    EXPECT_STREQ(AlgoName(ParseAlgo(name)), name);
  }
  try {
    ParseAlgo("hiero");
    FAIL() << "accepted 'hiero'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("hiro, hac"), std::string::npos) << e.what();
  }
}

TEST(BaselinesConfigTest, ImpossibleValuesAreRejected) {
  RlConfig dut;
  dut.hac_test_rate = 1.5;
  EXPECT_THROW(dut.Validate(), Error);
  dut = RlConfig{};
  dut.hiro_candidates = 1;
  EXPECT_THROW(dut.Validate(), Error);
  dut = RlConfig{};
  dut.hac_threshold = 0;
  EXPECT_THROW(dut.Validate(), Error);
}

TEST(BaselinesConfigTest, RunConfigKeysAreReadAndWrittenBack) {
  const config::RunConfig dut = config::ParseRunConfig(R"(
[run]
algo = "hac"
[algo]
hiro_candidates = 6
hac_test_rate = 0.25
hac_threshold = 0.4
transfer_worker = "/runs/gather/checkpoint.bin"
[exploration]
noise = 0.2
)",
                                                       "hac.toml");
  EXPECT_EQ(dut.algo.algo, Algo::kHac);
  EXPECT_EQ(dut.algo.hiro_candidates, 6);
  EXPECT_EQ(dut.algo.hac_test_rate, 0.25);
  EXPECT_EQ(dut.algo.hac_threshold, 0.4);
  EXPECT_EQ(dut.algo.transfer_worker, "/runs/gather/checkpoint.bin");
  EXPECT_EQ(dut.algo.hiro_action_noise, 0.2);  // HIRO's σ is the actors' exploration noise
  const config::RunConfig again = config::ParseRunConfig(config::ToToml(dut), "config.toml");
  EXPECT_EQ(again.algo.hac_test_rate, 0.25);
  EXPECT_EQ(again.algo.hac_threshold, 0.4);
  EXPECT_EQ(again.algo.hiro_candidates, 6);
  EXPECT_EQ(again.algo.transfer_worker, "/runs/gather/checkpoint.bin");
}

}  // namespace
}  // namespace cher::rl
