// Tests common/transport/weights.cc: weights versions split into fragments and reassembled in any
// order, with lost, duplicated and corrupted fragments and learner restarts.
#include "common/transport/weights.h"

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/transport/codec.h"
#include "common/transport/lcm_transport.h"
#include "common/util/check.h"
#include "tests/common/transport/sample_messages.h"

namespace cher::transport {
namespace {

using testing::kRunId;

WeightsVersion MakeVersion(int64_t incarnation, int64_t version, Rng& rng,
                           std::vector<size_t> sizes = {40000, 12345, 7}) {
  WeightsVersion w;
  w.learner_incarnation = incarnation;
  w.version = version;
  w.learner_steps = 1000 * version;
  w.config_hash = 0x5eed;
  for (size_t i = 0; i < sizes.size(); ++i) {
    w.net_names.push_back("net" + std::to_string(i));
    std::vector<float> params(sizes[i]);
    for (float& p : params) p = static_cast<float>(rng.Normal());
    w.net_params.push_back(std::move(params));
  }
  return w;
}

void Shuffle(std::vector<WeightsFragment>& v, Rng& rng) {
  for (size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[rng.Below(i)]);
}

/// Feeds fragments; returns every version they completed.
std::vector<WeightsVersion> Feed(WeightsReassembler& dut, const std::vector<WeightsFragment>& v) {
  std::vector<WeightsVersion> out;
  for (const WeightsFragment& f : v) {
    if (auto done = dut.Add(f)) out.push_back(std::move(*done));
  }
  return out;
}

TEST(WeightsTest, ChecksumAndByteOrderAreTheDocumentedOnes) {
  EXPECT_EQ(Fnv1a64({}), 0xcbf29ce484222325ULL);
  const uint8_t a[] = {'a'};
  EXPECT_EQ(Fnv1a64(a), 0xaf63dc4c8601ec8cULL);
  WeightsVersion w;
  w.net_names = {"x"};
  w.net_params = {{1.0f, -2.0f}};
  EXPECT_EQ(PackWeights(w), (std::vector<uint8_t>{0x00, 0x00, 0x80, 0x3f, 0x00, 0x00, 0x00, 0xc0}));
}

TEST(WeightsTest, ShuffledFragmentsThroughTheWireReassembleIdentically) {
  Rng rng(1);
  const WeightsVersion original = MakeVersion(77, 3, rng);
  std::vector<WeightsFragment> fragments = SplitWeights(original, kRunId, 123);
  const size_t payload_bytes = (40000 + 12345 + 7) * 4;
  ASSERT_EQ(fragments.size(), (payload_bytes + kMaxFragmentPayload - 1) / kMaxFragmentPayload);
  for (const WeightsFragment& f : fragments) {
    EXPECT_LE(f.payload.size(), static_cast<size_t>(kMaxFragmentPayload));
    EXPECT_EQ(f.total_bytes, static_cast<int64_t>(payload_bytes));
    EXPECT_EQ(static_cast<uint64_t>(f.payload_checksum), Fnv1a64(PackWeights(original)));
  }
  for (int trial = 0; trial < 5; ++trial) {
    Shuffle(fragments, rng);
    WeightsReassembler dut;
    std::vector<WeightsVersion> done;
    for (size_t i = 0; i < fragments.size(); ++i) {
      // every fragment goes through its encoding and the safe decoder
      const Decoded<WeightsFragment> wire =
          Decode<WeightsFragment>(Encode(fragments[i]), testing::TestExpectations());
      ASSERT_TRUE(wire.ok()) << wire.error().message;
      auto version = dut.Add(wire.value());
      EXPECT_EQ(version.has_value(), i + 1 == fragments.size()) << "fragment " << i;
      if (version) done.push_back(std::move(*version));
    }
    ASSERT_EQ(done.size(), 1u);
    EXPECT_EQ(done[0], original);
    EXPECT_EQ(dut.current_version(), 3);
    EXPECT_EQ(dut.pending_versions(), 0u);
  }
}

TEST(WeightsTest, MissingFragmentDropsOnlyThatVersion) {
  Rng rng(2);
  const WeightsVersion v1 = MakeVersion(5, 1, rng);
  const WeightsVersion v2 = MakeVersion(5, 2, rng);
  std::vector<WeightsFragment> f1 = SplitWeights(v1, kRunId, 0);
  const WeightsFragment lost = f1[1];
  f1.erase(f1.begin() + 1);
  WeightsReassembler dut;
  EXPECT_TRUE(Feed(dut, f1).empty());
  EXPECT_EQ(dut.pending_versions(), 1u);
  const std::vector<WeightsVersion> done = Feed(dut, SplitWeights(v2, kRunId, 0));
  ASSERT_EQ(done.size(), 1u);
  EXPECT_EQ(done[0], v2);
  EXPECT_EQ(dut.stats().versions_dropped, 1);
  EXPECT_EQ(dut.pending_versions(), 0u);
  // the lost fragment arriving late completes nothing: its version is older than the current
  EXPECT_FALSE(dut.Add(lost).has_value());
  EXPECT_EQ(dut.stats().stale_fragments, 1);
}

TEST(WeightsTest, InterleavedVersionsDeliverTheNewerAndDropTheOlder) {
  Rng rng(3);
  const WeightsVersion v2 = MakeVersion(5, 2, rng);
  const WeightsVersion v3 = MakeVersion(5, 3, rng);
  std::vector<WeightsFragment> f2 = SplitWeights(v2, kRunId, 0, 20000);
  std::vector<WeightsFragment> f3 = SplitWeights(v3, kRunId, 0, 20000);
  std::vector<WeightsFragment> mixed(f2.begin(), f2.end() - 1);  // v2 still lacks its last
  mixed.insert(mixed.end(), f3.begin(), f3.end());
  Shuffle(mixed, rng);
  WeightsReassembler dut;
  std::vector<WeightsVersion> done = Feed(dut, mixed);
  ASSERT_EQ(done.size(), 1u);
  EXPECT_EQ(done[0], v3);
  // v2 completes only now, but it is older than v3: it is not delivered
  EXPECT_FALSE(dut.Add(f2.back()).has_value());
  EXPECT_EQ(dut.current_version(), 3);
}

TEST(WeightsTest, NewLearnerIncarnationIsFollowedDespiteLowerVersions) {
  Rng rng(4);
  const int64_t old_learner = 1111, resumed = -2222;
  WeightsReassembler dut;
  ASSERT_EQ(Feed(dut, SplitWeights(MakeVersion(old_learner, 50, rng), kRunId, 0)).size(), 1u);
  const WeightsVersion fresh = MakeVersion(resumed, 1, rng);
  const std::vector<WeightsVersion> done = Feed(dut, SplitWeights(fresh, kRunId, 0));
  ASSERT_EQ(done.size(), 1u);
  EXPECT_EQ(done[0], fresh);
  EXPECT_EQ(dut.current_incarnation(), resumed);
  EXPECT_EQ(dut.current_version(), 1);
  // late weights of the old learner are ignored, the new learner's next version is taken
  EXPECT_TRUE(Feed(dut, SplitWeights(MakeVersion(old_learner, 51, rng), kRunId, 0)).empty());
  EXPECT_GT(dut.stats().stale_fragments, 0);
  EXPECT_EQ(Feed(dut, SplitWeights(MakeVersion(resumed, 2, rng), kRunId, 0)).size(), 1u);
  EXPECT_EQ(dut.current_version(), 2);
}

TEST(WeightsTest, AForgottenVersionSentAgainIsReturnedAgain) {
  // the eval actor plays a request again when the learner repeats it
  Rng rng(6);
  const WeightsVersion owed = MakeVersion(9, 4, rng);
  WeightsReassembler dut;
  ASSERT_EQ(Feed(dut, SplitWeights(owed, kRunId, 0)).size(), 1u);
  EXPECT_TRUE(Feed(dut, SplitWeights(owed, kRunId, 0)).empty());  // a repeat, not yet forgotten
  dut.ForgetCurrent();
  const std::vector<WeightsVersion> again = Feed(dut, SplitWeights(owed, kRunId, 0));
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0], owed);
  EXPECT_EQ(dut.stats().versions_completed, 2);
}

TEST(WeightsTest, DuplicateFragmentsAreHarmless) {
  Rng rng(5);
  const WeightsVersion original = MakeVersion(9, 4, rng);
  std::vector<WeightsFragment> fragments = SplitWeights(original, kRunId, 0, 9000);
  std::vector<WeightsFragment> doubled = fragments;
  doubled.insert(doubled.end(), fragments.begin(), fragments.end());
  Shuffle(doubled, rng);
  WeightsReassembler dut;
  const std::vector<WeightsVersion> done = Feed(dut, doubled);
  ASSERT_EQ(done.size(), 1u);
  EXPECT_EQ(done[0], original);
  EXPECT_EQ(dut.stats().duplicate_fragments + dut.stats().stale_fragments,
            static_cast<int64_t>(fragments.size()));
}

TEST(WeightsTest, CorruptedPayloadFailsTheChecksumAndTheNextVersionIsTaken) {
  Rng rng(6);
  std::vector<WeightsFragment> bad = SplitWeights(MakeVersion(9, 1, rng), kRunId, 0);
  bad[2].payload[17] ^= 0x01;
  WeightsReassembler dut;
  EXPECT_TRUE(Feed(dut, bad).empty());
  EXPECT_EQ(dut.stats().checksum_failures, 1);
  EXPECT_NE(dut.last_problem().find("checksum"), std::string::npos) << dut.last_problem();
  EXPECT_FALSE(dut.current_version().has_value());
  const WeightsVersion good = MakeVersion(9, 2, rng);
  const std::vector<WeightsVersion> done = Feed(dut, SplitWeights(good, kRunId, 0));
  ASSERT_EQ(done.size(), 1u);
  EXPECT_EQ(done[0], good);
}

TEST(WeightsTest, FragmentDisagreeingWithItsVersionIsRejected) {
  Rng rng(7);
  std::vector<WeightsFragment> fragments = SplitWeights(MakeVersion(9, 1, rng), kRunId, 0);
  fragments[1].payload_checksum ^= 1;
  WeightsReassembler dut;
  EXPECT_TRUE(Feed(dut, fragments).empty());
  EXPECT_EQ(dut.stats().rejected_fragments, 1);
}

TEST(WeightsTest, MemoryStaysBoundedWhateverArrives) {
  Rng rng(8);
  WeightsReassembler::Options options;
  options.max_total_bytes = 1 << 20;
  options.max_pending = 2;
  WeightsReassembler dut(options);
  // a version declared over the cap is refused before anything is held
  WeightsFragment huge = SplitWeights(MakeVersion(1, 1, rng, {1000}), kRunId, 0)[0];
  huge.total_bytes = int64_t{4} << 20;
  huge.fragment_count = 100;
  huge.net_params = {huge.total_bytes / 4};
  EXPECT_FALSE(dut.Add(huge).has_value());
  EXPECT_EQ(dut.stats().rejected_fragments, 1);
  EXPECT_EQ(dut.pending_bytes(), 0u);
  // many incomplete versions: never more than max_pending held, each within its total
  for (int64_t v = 1; v <= 20; ++v) {
    auto fragments = SplitWeights(MakeVersion(1, v, rng, {20000}), kRunId, 0);
    fragments.pop_back();
    EXPECT_TRUE(Feed(dut, fragments).empty());
    EXPECT_LE(dut.pending_versions(), 2u);
    EXPECT_LE(dut.pending_bytes(), 2u * 20000u * 4u);
  }
  EXPECT_EQ(dut.stats().versions_dropped, 18);
}

TEST(WeightsTest, SplitRejectsBadArguments) {
  Rng rng(9);
  const WeightsVersion w = MakeVersion(1, 1, rng, {10});
  EXPECT_THROW(SplitWeights(w, kRunId, 0, 0), cher::Error);
  EXPECT_THROW(SplitWeights(w, kRunId, 0, kMaxFragmentPayload + 1), cher::Error);
  WeightsVersion v0 = w;
  v0.version = 0;
  EXPECT_THROW(SplitWeights(v0, kRunId, 0), cher::Error);
  WeightsVersion empty = w;
  empty.net_params[0].clear();
  const auto fragments = SplitWeights(empty, kRunId, 0);
  ASSERT_EQ(fragments.size(), 1u);
  WeightsReassembler dut;
  EXPECT_EQ(Feed(dut, fragments).size(), 1u);
}

TEST(WeightsTest, PublishFragmentsSendsEveryFragmentInOrderAndPaced) {
  Rng rng(9);
  const WeightsVersion original = MakeVersion(5, 2, rng, {60000, 30000});  // 6 fragments
  const std::vector<WeightsFragment> fragments = SplitWeights(original, kRunId, 456);
  ASSERT_EQ(fragments.size(), 6u);
  LcmTransport lcm("memq://");
  std::vector<int32_t> indices;
  WeightsReassembler dut;
  std::vector<WeightsVersion> done;
  lcm.Subscribe(
      "W",
      [&](const std::string&, std::span<const uint8_t> bytes) {
        const Decoded<WeightsFragment> wire =
            Decode<WeightsFragment>(bytes, testing::TestExpectations());
        ASSERT_TRUE(wire.ok()) << wire.error().message;
        indices.push_back(wire.value().fragment_index);
        if (auto version = dut.Add(wire.value())) done.push_back(std::move(*version));
      },
      SubscribeOptions{/*queue_capacity=*/0});
  const auto gap = std::chrono::milliseconds(3);
  const auto start = std::chrono::steady_clock::now();
  PublishFragments(lcm, "W", fragments, gap);
  const auto elapsed = std::chrono::steady_clock::now() - start;
  while (lcm.HandleTimeout(0)) {
  }
  EXPECT_EQ(indices, (std::vector<int32_t>{0, 1, 2, 3, 4, 5}));
  ASSERT_EQ(done.size(), 1u);
  EXPECT_EQ(done[0], original);
  // five pauses between six fragments
  EXPECT_GE(elapsed, 5 * gap);
}

// Pauses come after every 60 KB of payload, not after every fragment: a version of frame-sized
// fragments is not slowed a thousandfold.
TEST(WeightsTest, PausesComeByTheBytesSentNotByTheFragments) {
  Rng rng(10);
  const WeightsVersion original = MakeVersion(5, 2, rng, {30000});  // 120 000 bytes
  const std::vector<WeightsFragment> fragments = SplitWeights(original, kRunId, 456, 1000);
  ASSERT_EQ(fragments.size(), 120u);
  LcmTransport lcm("memq://");
  const auto gap = std::chrono::milliseconds(20);
  const auto start = std::chrono::steady_clock::now();
  PublishFragments(lcm, "W", fragments, gap);
  const auto elapsed = std::chrono::steady_clock::now() - start;
  // one pause after the first 60 000 bytes; none after the last fragment
  EXPECT_GE(elapsed, gap);
  EXPECT_LT(elapsed, 2 * gap);
}

TEST(WeightsTest, FragmentsAreSizedByTheUrlUnlessTheConfigSaysOtherwise) {
  Rng rng(11);
  const WeightsVersion policy = MakeVersion(5, 1, rng, {250000, 80000});  // 1.32 MB, as Ant
  const std::string channel = "CHER/" + std::string(kRunId) + "/EVAL_WEIGHTS";
  const std::string host = "udpm://239.255.76.67:7667?ttl=0",
                    lan = "udpm://239.255.76.67:7667?ttl=1";
  EXPECT_EQ(WeightsFragmentPayload(0, host, policy, kRunId, channel), kMaxFragmentPayload);
  EXPECT_EQ(WeightsFragmentPayload(0, "memq://", policy, kRunId, channel), kMaxFragmentPayload);
  EXPECT_EQ(WeightsFragmentPayload(8000, lan, policy, kRunId, channel), 8000);
  // on a LAN: the largest payload whose datagram fits one frame
  const int32_t frame = WeightsFragmentPayload(0, lan, policy, kRunId, channel);
  WeightsVersion numbered = policy;
  const auto fragments = SplitWeights(numbered, kRunId, 1, frame);
  const size_t datagram = 8 + channel.size() + 1 + Encode(fragments.front()).size();
  EXPECT_EQ(datagram, size_t{kFrameDatagramBytes});
  EXPECT_GT(frame, 1000);
  // a policy a frame's payload would cut into more fragments than a version may have gets the
  // smallest payload within them; a configured one that does is refused, naming the key
  const WeightsVersion huge = MakeVersion(5, 1, rng, {2000000});  // 8 MB
  const int32_t wide = WeightsFragmentPayload(0, lan, huge, kRunId, channel);
  EXPECT_EQ(wide, (8000000 + Limits{}.max_fragments - 1) / Limits{}.max_fragments);
  EXPECT_LE(SplitWeights(huge, kRunId, 1, wide).size(), size_t(Limits{}.max_fragments));
  EXPECT_THROW(
      {
        try {
          WeightsFragmentPayload(1000, lan, huge, kRunId, channel);
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("learner.weights_fragment_bytes = 1000"),
                    std::string::npos)
              << e.what();
          throw;
        }
      },
      Error);
  EXPECT_EQ(WeightsResendCopies(0, host), 1);
  EXPECT_EQ(WeightsResendCopies(0, lan), 3);
  EXPECT_EQ(WeightsResendCopies(5, host), 5);
  // the actor's queue holds as many bytes of fragments whatever their size
  EXPECT_EQ(WeightsQueueCapacity(0, host), 512);
  EXPECT_GE(WeightsQueueCapacity(0, lan) * int64_t{frame}, int64_t{512} * kMaxFragmentPayload);
  EXPECT_GE(WeightsQueueCapacity(8000, lan) * int64_t{8000}, int64_t{512} * kMaxFragmentPayload);
}

}  // namespace
}  // namespace cher::transport
