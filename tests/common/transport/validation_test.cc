// Tests common/transport/validation.cc: hostile or damaged messages are rejected with the right
// reason and a message naming the field, without crashing or allocating from wire lengths.
#include "common/transport/validation.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cher/lcmt_heartbeat.hpp"
#include "common/transport/codec.h"
#include "tests/common/transport/alloc_probe.h"
#include "tests/common/transport/sample_messages.h"

namespace cher::transport {
namespace {

using testing::AllocProbe;
using testing::TestExpectations;

/// The field named `name` in a valid encoding of `T`.
template <typename T>
WireField FieldOf(const std::vector<uint8_t>& bytes, const std::string& name) {
  const auto [layout, error] = DescribeWire<T>(bytes);
  EXPECT_EQ(error, std::nullopt);
  for (const WireField& f : layout) {
    if (f.name == name) return f;
  }
  ADD_FAILURE() << "no field " << name;
  return {};
}

void PutBigEndian32(std::vector<uint8_t>& bytes, size_t offset, int32_t value) {
  const auto u = static_cast<uint32_t>(value);
  for (int i = 0; i < 4; ++i) bytes[offset + i] = static_cast<uint8_t>(u >> (24 - 8 * i));
}

/// Decodes `bytes`, demanding a rejection for `reason` whose message contains `text`, and that
/// decoding allocated no more than a small multiple of the input.
template <typename T>
void ExpectRejected(const std::vector<uint8_t>& bytes, RejectReason reason, const std::string& text,
                    const Expectations& expect = TestExpectations()) {
  std::optional<Decoded<T>> result;
  size_t largest = 0;
  {
    AllocProbe probe;
    result.emplace(Decode<T>(bytes, expect));
    largest = probe.largest();
  }
  ASSERT_FALSE(result->ok()) << "accepted, expected " << RejectReasonName(reason) << ": " << text;
  EXPECT_EQ(result->error().reason, reason) << result->error().message;
  EXPECT_NE(result->error().message.find(text), std::string::npos)
      << "message '" << result->error().message << "' lacks '" << text << "'";
  EXPECT_LE(largest, 2 * bytes.size() + 4096) << "decoding allocated " << largest << " bytes";
}

TransitionChunk SampleChunk(uint64_t seed) {
  Rng rng(seed);
  return testing::RandomChunk(rng, testing::kDims);
}

TEST(ValidationTest, ReasonNamesAreStable) {
  const char* names[] = {"fingerprint", "truncated",  "length", "foreign_run",
                         "dimensions",  "non_finite", "range"};
  for (int i = 0; i < kNumRejectReasons; ++i) {
    EXPECT_EQ(RejectReasonName(static_cast<RejectReason>(i)), names[i]);
  }
  RejectCounts dut;
  dut.Add(RejectReason::kRange);
  dut.Add(DecodeError{RejectReason::kRange, "x"});
  dut.Add(RejectReason::kTruncated);
  EXPECT_EQ(dut.count(RejectReason::kRange), 2);
  EXPECT_EQ(dut.total(), 3);
  EXPECT_EQ(dut.ToString(),
            "fingerprint=0 truncated=1 length=0 foreign_run=0 dimensions=0 non_finite=0 range=2");
}

TEST(ValidationTest, RejectsWrongDimensionsNamingTheField) {
  TransitionChunk chunk = SampleChunk(1);
  Expectations expect = TestExpectations();
  expect.dims->obs_dim = chunk.obs_dim - 1;
  ExpectRejected<TransitionChunk>(Encode(chunk), RejectReason::kDimensions,
                                  "chunk obs_dim is 7, expected 6", expect);
  expect = TestExpectations();
  expect.dims->action_dim = 5;
  ExpectRejected<TransitionChunk>(Encode(chunk), RejectReason::kDimensions,
                                  "chunk action_dim is 4, expected 5", expect);
}

TEST(ValidationTest, RejectsNonFiniteValues) {
  TransitionChunk chunk = SampleChunk(2);
  chunk.obs[3] = std::numeric_limits<float>::quiet_NaN();
  ExpectRejected<TransitionChunk>(Encode(chunk), RejectReason::kNonFinite, "chunk obs[3] is nan");
  chunk = SampleChunk(2);
  chunk.reward[0] = -std::numeric_limits<float>::infinity();
  ExpectRejected<TransitionChunk>(Encode(chunk), RejectReason::kNonFinite,
                                  "chunk reward[0] is -inf");

  Rng rng(3);
  EpisodeSummary episode = testing::RandomEpisode(rng);
  episode.episode_return = std::numeric_limits<double>::infinity();
  ExpectRejected<EpisodeSummary>(Encode(episode), RejectReason::kNonFinite,
                                 "episode summary episode_return is inf");
  Metrics metrics = testing::RandomMetrics(rng);
  metrics.names = {"critic_loss_worker"};
  metrics.values = {std::nan("")};
  ExpectRejected<Metrics>(Encode(metrics), RejectReason::kNonFinite, "metrics values[0] is nan");
  Heartbeat heartbeat = testing::RandomHeartbeat(rng);
  heartbeat.rss_mb = std::nan("");
  ExpectRejected<Heartbeat>(Encode(heartbeat), RejectReason::kNonFinite, "heartbeat rss_mb");
}

TEST(ValidationTest, RejectsForeignRun) {
  TransitionChunk chunk = SampleChunk(4);
  chunk.run_id = "ant-maze-cher-s2-ffffff";
  ExpectRejected<TransitionChunk>(
      Encode(chunk), RejectReason::kForeignRun,
      "chunk run_id is 'ant-maze-cher-s2-ffffff', expected 'point-maze-cher-s1-a1b2c3'");
  Rng rng(5);
  Control control = testing::RandomControl(rng);
  control.run_id = "other";
  ExpectRejected<Control>(Encode(control), RejectReason::kForeignRun, "control run_id is 'other'");
  // an observer with no run accepts every run
  Expectations any = TestExpectations();
  any.run_id.clear();
  EXPECT_TRUE(Decode<Control>(Encode(control), any).ok());
}

TEST(ValidationTest, RejectsNegativeAndHugeCountsBeforeAllocating) {
  const std::vector<uint8_t> valid = Encode(SampleChunk(6));
  const WireField steps = FieldOf<TransitionChunk>(valid, "num_steps");
  for (const int32_t bad :
       {-1, std::numeric_limits<int32_t>::min(), 16385, std::numeric_limits<int32_t>::max()}) {
    std::vector<uint8_t> bytes = valid;
    PutBigEndian32(bytes, steps.offset, bad);
    ExpectRejected<TransitionChunk>(
        bytes, RejectReason::kLength,
        "chunk num_steps is " + std::to_string(bad) + ", expected 0..16384");
  }
  // within the limit but more than the buffer holds: the bytes cannot be there
  std::vector<uint8_t> bytes = valid;
  PutBigEndian32(bytes, steps.offset, 16000);
  ExpectRejected<TransitionChunk>(bytes, RejectReason::kTruncated, "chunk obs needs 448000 bytes");

  Rng rng(7);
  const std::vector<uint8_t> fragment = Encode(testing::RandomFragment(rng));
  bytes = fragment;
  PutBigEndian32(bytes, FieldOf<WeightsFragment>(fragment, "payload_size").offset, 1 << 30);
  ExpectRejected<WeightsFragment>(bytes, RejectReason::kLength,
                                  "weights fragment payload_size is 1073741824, expected 0..60000");
  bytes = fragment;
  PutBigEndian32(bytes, FieldOf<WeightsFragment>(fragment, "num_nets").offset, -7);
  ExpectRejected<WeightsFragment>(bytes, RejectReason::kLength,
                                  "weights fragment num_nets is -7, expected 0..64");
}

TEST(ValidationTest, RejectsBadStringLengths) {
  Rng rng(8);
  const std::vector<uint8_t> valid = Encode(testing::RandomHeartbeat(rng));
  const WireField length = FieldOf<Heartbeat>(valid, "hostname length");
  for (const int32_t bad : {0, -5, std::numeric_limits<int32_t>::max()}) {
    std::vector<uint8_t> bytes = valid;
    PutBigEndian32(bytes, length.offset, bad);
    ExpectRejected<Heartbeat>(bytes, RejectReason::kLength,
                              "heartbeat hostname length is " + std::to_string(bad));
  }
  // the generated decoder itself is unsafe here: a zero length makes it assign (size_t)-1 bytes
  std::vector<uint8_t> bytes = valid;
  PutBigEndian32(bytes, length.offset, 0);
  cher::lcmt_heartbeat raw;
  EXPECT_ANY_THROW(raw.decode(bytes.data(), 0, static_cast<int>(bytes.size())));
  // a length that skips the NUL terminator
  bytes = valid;
  const WireField chars = FieldOf<Heartbeat>(valid, "hostname");
  bytes[chars.offset + chars.size - 1] = 'x';
  ExpectRejected<Heartbeat>(bytes, RejectReason::kLength, "heartbeat hostname");
}

TEST(ValidationTest, RejectsEveryTruncation) {
  const std::vector<uint8_t> valid = Encode(SampleChunk(9));
  for (size_t size = 0; size < valid.size(); ++size) {
    const std::vector<uint8_t> prefix(valid.begin(), valid.begin() + size);
    const auto error = ValidateWire<TransitionChunk>(prefix, TestExpectations());
    ASSERT_TRUE(error.has_value()) << "a " << size << "-byte prefix passed";
    EXPECT_EQ(error->reason, RejectReason::kTruncated) << error->message;
  }
  ExpectRejected<TransitionChunk>({valid.begin(), valid.begin() + 100}, RejectReason::kTruncated,
                                  "message truncated");
}

TEST(ValidationTest, RejectsTrailingBytes) {
  std::vector<uint8_t> bytes = Encode(SampleChunk(10));
  const size_t size = bytes.size();
  bytes.push_back(0);
  ExpectRejected<TransitionChunk>(bytes, RejectReason::kLength,
                                  "encoding ends at byte " + std::to_string(size));
}

TEST(ValidationTest, RejectsAnotherTypeByFingerprint) {
  Rng rng(11);
  ExpectRejected<TransitionChunk>(Encode(testing::RandomHeartbeat(rng)), RejectReason::kFingerprint,
                                  "is lcmt_heartbeat's, expected lcmt_transition_chunk");
  std::vector<uint8_t> bytes = Encode(SampleChunk(12));
  bytes[0] ^= 0x80;
  ExpectRejected<TransitionChunk>(bytes, RejectReason::kFingerprint, "not a cher message");
}

TEST(ValidationTest, RejectsOutOfRangeValues) {
  TransitionChunk chunk = SampleChunk(13);
  chunk.done[0] = 2;
  ExpectRejected<TransitionChunk>(Encode(chunk), RejectReason::kRange,
                                  "chunk done[0] is 2, expected 0 or 1");
  chunk = SampleChunk(13);
  chunk.Resize(0, 0);
  ExpectRejected<TransitionChunk>(Encode(chunk), RejectReason::kRange,
                                  "chunk num_steps is 0, expected 1..16384");

  Rng rng(14);
  WeightsFragment fragment = testing::RandomFragment(rng);
  fragment.fragment_index = fragment.fragment_count;
  ExpectRejected<WeightsFragment>(Encode(fragment), RejectReason::kRange,
                                  "weights fragment fragment_index is");
  fragment = testing::RandomFragment(rng);
  fragment.total_bytes += 4;
  ExpectRejected<WeightsFragment>(Encode(fragment), RejectReason::kRange, "net_params add up to");

  Control control = testing::RandomControl(rng);
  control.command = static_cast<ControlCommand>(7);
  ExpectRejected<Control>(Encode(control), RejectReason::kRange, "control command is 7");

  Heartbeat heartbeat = testing::RandomHeartbeat(rng);
  heartbeat.role = "pirate";
  ExpectRejected<Heartbeat>(Encode(heartbeat), RejectReason::kRange,
                            "heartbeat role is 'pirate', expected one of learner");

  // a flag byte of 2 would be lost converting to bool, so it is rejected on the wire
  std::vector<uint8_t> bytes = Encode(testing::RandomEpisode(rng));
  bytes[FieldOf<EpisodeSummary>(bytes, "is_eval").offset] = 2;
  ExpectRejected<EpisodeSummary>(bytes, RejectReason::kRange, "episode summary is_eval is 2");

  IngestRecord ingest = testing::RandomIngest(rng);
  ingest.updates_after = ingest.updates_before - 1;
  ExpectRejected<IngestRecord>(Encode(ingest), RejectReason::kRange,
                               "ingest record updates_after is");
}

TEST(ValidationTest, CheckMessageCatchesInconsistentPlainStructs) {
  TransitionChunk dut = SampleChunk(15);
  dut.goal.push_back(1.0f);
  const auto error = CheckMessage(dut, TestExpectations());
  ASSERT_TRUE(error.has_value());
  EXPECT_EQ(error->reason, RejectReason::kDimensions);
  EXPECT_NE(error->message.find("chunk goal holds"), std::string::npos) << error->message;
}

}  // namespace
}  // namespace cher::transport
