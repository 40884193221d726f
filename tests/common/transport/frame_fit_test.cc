// Tests common/transport/frame_fit.cc: on a LAN a chunk is as many steps as one Ethernet frame
// holds, on one host the configured number.
#include "common/transport/frame_fit.h"

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "tests/common/transport/sample_messages.h"

namespace cher::transport {
namespace {

constexpr char kHost[] = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608";
constexpr char kLan[] = "udpm://239.255.76.67:7667?ttl=1&recv_buf_size=8388608";

// An Ant Maze chunk's shape: obs 30, context 2, goal 2, action 8, two info values.
TransitionChunk AntMazeHeader() {
  TransitionChunk header;
  header.run_id = testing::kRunId;
  header.env_name = "ant-maze";
  header.obs_dim = 30;
  header.context_dim = 2;
  header.goal_dim = 2;
  header.action_dim = 8;
  header.info_names = {"success", "distance"};
  return header;
}

// The datagram a chunk of `steps` steps of `header`'s shape makes on `channel`.
int64_t DatagramOf(TransitionChunk chunk, int steps, const std::string& channel) {
  chunk.Resize(steps, static_cast<int32_t>(chunk.info_names.size()));
  return DatagramBytes(channel, static_cast<int64_t>(Encode(chunk).size()));
}

TEST(FrameFitTest, OnALanAChunkIsTheMostStepsOneFrameHolds) {
  const TransitionChunk header = AntMazeHeader();
  const std::string channel = ChannelName(testing::kRunId, Stream::kTransitions);
  EXPECT_EQ(ChunkStepsForUrl(header, 50, kHost, channel), 50);
  EXPECT_EQ(ChunkStepsForUrl(header, 50, "memq://", channel), 50);
  const int steps = ChunkStepsForUrl(header, 50, kLan, channel);
  ASSERT_GE(steps, 1);
  EXPECT_LT(steps, 50);
  EXPECT_LE(DatagramOf(header, steps, channel), kFrameDatagramBytes);
  EXPECT_GT(DatagramOf(header, steps + 1, channel), kFrameDatagramBytes);
  // never more than configured
  EXPECT_EQ(ChunkStepsForUrl(header, 1, kLan, channel), 1);
}

TEST(FrameFitTest, AStepLargerThanAFrameStillTravelsAndFramesKeepTheirCount) {
  TransitionChunk wide = AntMazeHeader();
  wide.obs_dim = 400;  // a step alone is more than a frame
  const std::string channel = ChannelName(testing::kRunId, Stream::kTransitions);
  EXPECT_EQ(ChunkStepsForUrl(wide, 50, kLan, channel), 1);
  // a chunk with frames is sized by its own budget (rl::ChunkStepsWithinBudget), not a frame's
  TransitionChunk visual = AntMazeHeader();
  visual.image_bytes = 32 * 32 * 3;
  EXPECT_EQ(ChunkStepsForUrl(visual, 50, kLan, channel), 50);
}

}  // namespace
}  // namespace cher::transport
