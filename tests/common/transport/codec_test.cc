// Tests common/transport/codec.cc: every message type survives encode, a real memq:// LCM
// instance, safe decode and conversion back, unchanged.
#include "common/transport/codec.h"

#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include "common/transport/channels.h"
#include "common/transport/lcm_transport.h"
#include "common/util/check.h"
#include "tests/common/transport/sample_messages.h"

namespace cher::transport {
namespace {

using testing::kRunId;
using testing::RandomMessage;
using testing::TestExpectations;

template <typename T>
class CodecTest : public ::testing::Test {};

using AllTypes = ::testing::Types<TransitionChunk, WeightsFragment, EpisodeSummary, Metrics,
                                  Heartbeat, Control, IngestRecord, ConfigMessage>;
TYPED_TEST_SUITE(CodecTest, AllTypes);

TYPED_TEST(CodecTest, RoundTripThroughMemqLcm) {
  using T = TypeParam;
  LcmTransport dut("memq://");
  const std::string channel = ChannelName(kRunId, Stream::kMetrics);
  const Expectations expect = TestExpectations();
  std::vector<std::vector<uint8_t>> received;
  dut.Subscribe(channel, [&received](const std::string&, std::span<const uint8_t> bytes) {
    received.emplace_back(bytes.begin(), bytes.end());
  });

  Rng rng(11);
  for (int i = 0; i < 20; ++i) {
    const T original = RandomMessage<T>(rng);
    ASSERT_EQ(CheckMessage(original, expect), std::nullopt) << "sample " << i << " is invalid";
    const std::vector<uint8_t> bytes = Encode(original);
    dut.Publish(channel, bytes);
    ASSERT_TRUE(dut.HandleTimeout(1000)) << "message " << i << " never arrived";
    ASSERT_EQ(received.size(), 1u);
    EXPECT_EQ(received[0], bytes);
    ASSERT_EQ(ValidateWire<T>(received[0], expect), std::nullopt);
    const Decoded<T> decoded = Decode<T>(received[0], expect);
    ASSERT_TRUE(decoded.ok()) << decoded.error().message;
    EXPECT_EQ(decoded.value(), original) << "message " << i << " changed in transit";
    received.clear();
  }
}

TYPED_TEST(CodecTest, DecodedEncodingIsByteIdentical) {
  using T = TypeParam;
  Rng rng(12);
  for (int i = 0; i < 50; ++i) {
    const std::vector<uint8_t> bytes = Encode(RandomMessage<T>(rng));
    const Decoded<T> decoded = Decode<T>(bytes, TestExpectations());
    ASSERT_TRUE(decoded.ok()) << decoded.error().message;
    EXPECT_EQ(Encode(decoded.value()), bytes);
  }
}

TEST(CodecTest, ChunkWithoutGoalOrContextRoundTrips) {
  Rng rng(13);
  const ExpectedDims flat{29, 0, 0, 8};
  Expectations expect = TestExpectations();
  expect.dims = flat;
  const TransitionChunk original = testing::RandomChunk(rng, flat, 40);
  const Decoded<TransitionChunk> decoded = Decode<TransitionChunk>(Encode(original), expect);
  ASSERT_TRUE(decoded.ok()) << decoded.error().message;
  EXPECT_EQ(decoded.value(), original);
  EXPECT_TRUE(decoded.value().goal.empty());
}

TEST(CodecTest, EncodeRejectsInconsistentChunk) {
  Rng rng(14);
  TransitionChunk dut = testing::RandomChunk(rng, testing::kDims);
  dut.obs.pop_back();
  try {
    Encode(dut);
    FAIL() << "a chunk with a short obs array was encoded";
  } catch (const cher::Error& e) {
    EXPECT_NE(std::string(e.what()).find("obs holds"), std::string::npos) << e.what();
  }
}

TEST(CodecTest, EncodeRejectsStringsWithNul) {
  Rng rng(15);
  Heartbeat dut = testing::RandomHeartbeat(rng);
  dut.hostname = std::string("ho\0st", 5);
  EXPECT_THROW(Encode(dut), cher::Error);
}

TEST(CodecTest, EncodeRejectsMismatchedNamedValues) {
  Rng rng(16);
  Metrics dut = testing::RandomMetrics(rng);
  dut.names.push_back("extra");
  EXPECT_THROW(Encode(dut), cher::Error);
}

}  // namespace
}  // namespace cher::transport
