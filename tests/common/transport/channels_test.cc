// Tests common/transport/channels.cc: channel names and LCM's 63-character limit.
#include "common/transport/channels.h"

#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "common/util/check.h"

namespace cher::transport {
namespace {

TEST(ChannelsTest, NamesFollowTheContract) {
  EXPECT_EQ(ChannelName("point-maze-cher-s1-a1b2c3", Stream::kTransitions),
            "CHER/point-maze-cher-s1-a1b2c3/TRANSITIONS");
  EXPECT_EQ(ChannelName("r", Stream::kWeights), "CHER/r/WEIGHTS");
  EXPECT_EQ(StreamName(Stream::kIngest), "INGEST");
  EXPECT_EQ(StreamName(Stream::kConfig), "CONFIG");
}

TEST(ChannelsTest, LongestRunIdFitsAndOneMoreDoesNot) {
  // the longest stream, EVAL_WEIGHTS, decides how long a run id may be
  const std::string longest(45, 'a');
  EXPECT_EQ(ChannelName(longest, Stream::kEvalWeights).size(), kMaxChannelLength);
  try {
    ChannelName(longest + "a", Stream::kHeartbeat);
    FAIL() << "a 46-character run_id was accepted";
  } catch (const cher::Error& e) {
    EXPECT_NE(std::string(e.what()).find("at most 63"), std::string::npos) << e.what();
  }
}

TEST(ChannelsTest, RejectsBadRunIds) {
  EXPECT_THROW(ChannelName("", Stream::kMetrics), cher::Error);
  EXPECT_THROW(ChannelName("a/b", Stream::kMetrics), cher::Error);
  EXPECT_THROW(ChannelName("a b", Stream::kMetrics), cher::Error);
  EXPECT_THROW(ChannelName("a*", Stream::kMetrics), cher::Error);
}

TEST(ChannelsTest, RunPatternMatchesOnlyThatRun) {
  const std::regex dut(RunChannelPattern("ant.v2-cher-s1-abc123"));
  EXPECT_TRUE(std::regex_match(ChannelName("ant.v2-cher-s1-abc123", Stream::kControl), dut));
  EXPECT_TRUE(std::regex_match(ChannelName("ant.v2-cher-s1-abc123", Stream::kEvalWeights), dut));
  EXPECT_FALSE(std::regex_match(ChannelName("antxv2-cher-s1-abc123", Stream::kControl), dut));
  EXPECT_FALSE(std::regex_match(ChannelName("ant.v2-cher-s1-abc1234", Stream::kControl), dut));
}

}  // namespace
}  // namespace cher::transport
