// Tests that the message descriptions (common/messages/message_fields.h) and the coder driven by
// them (common/transport/codec.cc) agree with lcm-gen's code for the same .lcm files: the
// fingerprint computed from each description is lcm-gen's, lcm-gen's decoder reads every byte we
// encode and its encoder writes the same bytes back, and what lcm-gen encodes we decode.
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "cher/lcmt_config.hpp"
#include "cher/lcmt_control.hpp"
#include "cher/lcmt_episode_summary.hpp"
#include "cher/lcmt_heartbeat.hpp"
#include "cher/lcmt_image_transition_chunk.hpp"
#include "cher/lcmt_ingest_record.hpp"
#include "cher/lcmt_metrics.hpp"
#include "cher/lcmt_transition_chunk.hpp"
#include "cher/lcmt_weights_fragment.hpp"
#include "common/messages/message_fields.h"
#include "common/transport/codec.h"
#include "tests/common/transport/sample_messages.h"

namespace cher::transport {
namespace {

namespace fd = cher::fields;

template <typename Description, typename Lcm>
struct Pair {
  using Fields = Description;
  using Generated = Lcm;
};

template <typename P>
class LcmGenAgreementTest : public ::testing::Test {};

using AllPairs = ::testing::Types<
    Pair<fd::TransitionChunkFields, lcmt_transition_chunk>,
    Pair<fd::ImageTransitionChunkFields, lcmt_image_transition_chunk>,
    Pair<fd::WeightsFragmentFields, lcmt_weights_fragment>,
    Pair<fd::EpisodeSummaryFields, lcmt_episode_summary>, Pair<fd::MetricsFields, lcmt_metrics>,
    Pair<fd::HeartbeatFields, lcmt_heartbeat>, Pair<fd::ControlFields, lcmt_control>,
    Pair<fd::IngestRecordFields, lcmt_ingest_record>, Pair<fd::ConfigMessageFields, lcmt_config>>;
TYPED_TEST_SUITE(LcmGenAgreementTest, AllPairs);

// a random message of the description's plain type; for version 2 of the chunk, one with frames
template <typename Fields>
typename Fields::Plain Sample(Rng& rng) {
  using Plain = typename Fields::Plain;
  Plain message = testing::RandomMessage<Plain>(rng);
  if constexpr (std::is_same_v<Fields, fd::ImageTransitionChunkFields>) {
    message.image_bytes = 12;
    message.image.assign(static_cast<size_t>(message.num_steps) * 12, 7);
    message.next_image.assign(message.image.size(), 9);
  }
  return message;
}

TYPED_TEST(LcmGenAgreementTest, FingerprintIsLcmGens) {
  using Fields = typename TypeParam::Fields;
  using Lcm = typename TypeParam::Generated;
  EXPECT_EQ(fd::LcmFingerprint<Fields>(), static_cast<uint64_t>(Lcm::getHash()))
      << Fields::kLcmName << "'s description differs from its .lcm file";
  EXPECT_EQ(Fields::kLcmName, Lcm::getTypeName());
}

TYPED_TEST(LcmGenAgreementTest, LcmGenReadsAndRewritesOurBytes) {
  using Fields = typename TypeParam::Fields;
  using Lcm = typename TypeParam::Generated;
  Rng rng(31);
  for (int i = 0; i < 30; ++i) {
    const std::vector<uint8_t> ours = Encode(Sample<Fields>(rng));
    Lcm generated;
    ASSERT_EQ(generated.decode(ours.data(), 0, static_cast<int>(ours.size())),
              static_cast<int>(ours.size()))
        << "lcm-gen's decoder did not read all of sample " << i;
    std::vector<uint8_t> theirs(static_cast<size_t>(generated.getEncodedSize()));
    ASSERT_EQ(generated.encode(theirs.data(), 0, static_cast<int>(theirs.size())),
              static_cast<int>(theirs.size()));
    EXPECT_EQ(theirs, ours) << "sample " << i << " re-encoded by lcm-gen differs";
  }
}

TYPED_TEST(LcmGenAgreementTest, WeDecodeWhatLcmGenEncodes) {
  using Fields = typename TypeParam::Fields;
  using Plain = typename Fields::Plain;
  using Lcm = typename TypeParam::Generated;
  Rng rng(32);
  for (int i = 0; i < 30; ++i) {
    const Plain original = Sample<Fields>(rng);
    const std::vector<uint8_t> ours = Encode(original);
    Lcm generated;
    generated.decode(ours.data(), 0, static_cast<int>(ours.size()));
    std::vector<uint8_t> theirs(static_cast<size_t>(generated.getEncodedSize()));
    generated.encode(theirs.data(), 0, static_cast<int>(theirs.size()));
    Expectations expect = testing::TestExpectations();
    if constexpr (std::is_same_v<Plain, TransitionChunk>) {
      expect.dims->image_bytes = original.image_bytes;
    }
    const Decoded<Plain> decoded = Decode<Plain>(theirs, expect);
    ASSERT_TRUE(decoded.ok()) << decoded.error().message;
    EXPECT_EQ(decoded.value(), original) << "sample " << i;
  }
}

}  // namespace
}  // namespace cher::transport
