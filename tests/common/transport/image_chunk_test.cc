// Tests the chunk version with frames (lcmt_image_transition_chunk): bytes round trip, both
// versions decoded by one Decode, and damaged or mismatched frames rejected with a reason.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/rl/chunk_builder.h"
#include "common/transport/codec.h"
#include "common/transport/validation.h"
#include "common/util/check.h"
#include "tests/common/transport/sample_messages.h"

namespace cher::transport {
namespace {

constexpr int kFrameBytes = 32 * 32 * 3;

ExpectedDims FrameDims() {
  ExpectedDims dims = testing::kDims;
  dims.image_bytes = kFrameBytes;
  return dims;
}

Expectations FrameExpectations() {
  Expectations e = testing::TestExpectations();
  e.dims = FrameDims();
  return e;
}

TransitionChunk FrameChunk(uint64_t seed, int steps = 5) {
  Rng rng(seed);
  TransitionChunk chunk = testing::RandomChunk(rng, testing::kDims, steps);
  chunk.image_bytes = kFrameBytes;
  chunk.Resize(chunk.num_steps, static_cast<int32_t>(chunk.info_names.size()));
  Rng fill(seed + 1);
  for (auto* frames : {&chunk.image, &chunk.next_image}) {
    for (uint8_t& b : *frames) b = static_cast<uint8_t>(fill.Below(256));
  }
  // Resize zeroed the other arrays; the round trip compares whatever they hold
  return chunk;
}

TEST(ImageChunkTest, FramesRoundTripAsBytesInTheSecondVersion) {
  const TransitionChunk chunk = FrameChunk(3);
  const std::vector<uint8_t> bytes = Encode(chunk);
  EXPECT_TRUE(IsImageChunk(bytes));
  // two frames of bytes a step, not of floats
  EXPECT_LT(bytes.size(), static_cast<size_t>(chunk.num_steps) * (2 * kFrameBytes + 1024));
  const auto decoded = Decode<TransitionChunk>(bytes, FrameExpectations());
  ASSERT_TRUE(decoded.ok()) << decoded.error().message;
  EXPECT_EQ(decoded.value(), chunk);
}

TEST(ImageChunkTest, AChunkWithoutFramesKeepsTheFirstVersion) {
  Rng rng(4);
  const TransitionChunk chunk = testing::RandomChunk(rng, testing::kDims);
  const std::vector<uint8_t> bytes = Encode(chunk);
  EXPECT_FALSE(IsImageChunk(bytes));
  const auto decoded = Decode<TransitionChunk>(bytes, testing::TestExpectations());
  ASSERT_TRUE(decoded.ok()) << decoded.error().message;
  EXPECT_EQ(decoded.value(), chunk);
}

TEST(ImageChunkTest, AReceiverExpectingFramesRejectsAChunkWithoutThemAndViceVersa) {
  Rng rng(5);
  const auto plain = Decode<TransitionChunk>(Encode(testing::RandomChunk(rng, testing::kDims)),
                                             FrameExpectations());
  ASSERT_FALSE(plain.ok());
  EXPECT_EQ(plain.error().reason, RejectReason::kDimensions);
  EXPECT_NE(plain.error().message.find("carries no frames"), std::string::npos)
      << plain.error().message;
  const auto framed = Decode<TransitionChunk>(Encode(FrameChunk(6)), testing::TestExpectations());
  ASSERT_FALSE(framed.ok());
  EXPECT_EQ(framed.error().reason, RejectReason::kDimensions);
  EXPECT_NE(framed.error().message.find("image_bytes is 3072, expected 0"), std::string::npos)
      << framed.error().message;
}

TEST(ImageChunkTest, AFrameOfTheWrongSizeIsRejectedNamingTheField) {
  TransitionChunk chunk = FrameChunk(7);
  chunk.image_bytes = 16 * 16 * 3;
  chunk.Resize(chunk.num_steps, static_cast<int32_t>(chunk.info_names.size()));
  const auto decoded = Decode<TransitionChunk>(Encode(chunk), FrameExpectations());
  ASSERT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.error().reason, RejectReason::kDimensions);
  EXPECT_NE(decoded.error().message.find("image_bytes is 768, expected 3072"), std::string::npos)
      << decoded.error().message;
}

TEST(ImageChunkTest, ATruncatedFrameIsRejectedAtEveryCut) {
  const std::vector<uint8_t> bytes = Encode(FrameChunk(8, 2));
  const auto [layout, error] = DescribeWire<TransitionChunk>(bytes);
  ASSERT_EQ(error, std::nullopt);
  ASSERT_EQ(layout.back().name, "next_image");
  // cut inside the frames, at their boundaries and one byte short of the end
  const size_t image_start = layout[layout.size() - 2].offset;
  for (const size_t keep : {image_start, image_start + 1, image_start + kFrameBytes,
                            layout.back().offset + 7, bytes.size() - 1}) {
    const std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<ptrdiff_t>(keep));
    const auto decoded = Decode<TransitionChunk>(cut, FrameExpectations());
    ASSERT_FALSE(decoded.ok()) << "accepted a chunk cut to " << keep << " bytes";
    EXPECT_EQ(decoded.error().reason, RejectReason::kTruncated) << decoded.error().message;
  }
}

TEST(ImageChunkTest, ANestedStepCountThatDisagreesIsRejected) {
  std::vector<uint8_t> bytes = Encode(FrameChunk(9, 3));
  const auto [layout, error] = DescribeWire<TransitionChunk>(bytes);
  ASSERT_EQ(error, std::nullopt);
  // the second num_steps (the frames' count) is the one after the nested chunk's fields
  size_t offset = 0;
  int seen = 0;
  for (const WireField& f : layout) {
    if (f.name == "num_steps" && ++seen == 2) offset = f.offset;
  }
  ASSERT_GT(offset, 0u);
  bytes[offset + 3] = 2;  // 3 → 2, big-endian low byte
  const auto decoded = Decode<TransitionChunk>(bytes, FrameExpectations());
  ASSERT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.error().reason, RejectReason::kDimensions) << decoded.error().message;
  EXPECT_NE(decoded.error().message.find("expected the nested chunk's 3"), std::string::npos)
      << decoded.error().message;
}

TEST(ImageChunkTest, EncodeRefusesFramesWithoutTheirSize) {
  TransitionChunk chunk = FrameChunk(10);
  chunk.image_bytes = 0;
  EXPECT_THROW(Encode(chunk), Error);
  chunk.image_bytes = kFrameBytes;
  chunk.next_image.pop_back();
  EXPECT_THROW(Encode(chunk), Error);
}

TEST(ImageChunkTest, ChunksWithFramesAreSizedToOneDatagram) {
  TransitionChunk header;
  header.run_id = testing::kRunId;
  header.env_name = "visual-ant-maze";
  header.obs_dim = 30;
  header.context_dim = 2;
  header.goal_dim = 2;
  header.action_dim = 8;
  const std::vector<std::string> info = {"success", "distance"};
  // without frames the configured 50 steps fit, with them fewer do
  EXPECT_EQ(rl::ChunkStepsWithinBudget(header, 2, 50), 50);
  header.image_bytes = kFrameBytes;
  const int steps = rl::ChunkStepsWithinBudget(header, 2, 50);
  EXPECT_GE(steps, 5);
  EXPECT_LT(steps, 50);
  rl::ChunkBuilder builder(header, info, 50);
  ASSERT_EQ(builder.chunk_steps(), steps);
  std::vector<float> obs(30, 1.f), context(2), goal(2), action(8);
  std::vector<double> values(2);
  std::vector<uint8_t> frame(kFrameBytes, 7), next_frame(kFrameBytes, 8);
  rl::StepRecord step;
  step.obs = step.next_obs = obs.data();
  step.context = step.next_context = context.data();
  step.goal = goal.data();
  step.action = action.data();
  step.info = values.data();
  step.image = frame.data();
  step.next_image = next_frame.data();
  bool full = false;
  for (int i = 0; i < steps && !full; ++i) full = builder.Add(step);
  ASSERT_TRUE(full);
  const std::vector<uint8_t> bytes = Encode(builder.chunk());
  EXPECT_LE(static_cast<int64_t>(bytes.size()), rl::kChunkByteBudget);
  // one step more would not have fitted
  EXPECT_GT(static_cast<int64_t>(bytes.size()) + 2 * kFrameBytes, rl::kChunkByteBudget - 1024);
  const auto decoded = Decode<TransitionChunk>(bytes, Expectations{});
  ASSERT_TRUE(decoded.ok()) << decoded.error().message;
  EXPECT_EQ(decoded.value().image[kFrameBytes * (steps - 1)], 7);
  EXPECT_EQ(decoded.value().next_image[kFrameBytes * steps - 1], 8);
}

}  // namespace
}  // namespace cher::transport
