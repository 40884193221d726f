// Pins the fingerprint of every LCM type: a change to a field's name, type or array shape changes
// it, and with it what old logs, journals and other builds can read (DESIGN.md §2). A new message
// version is a new type (as lcmt_image_transition_chunk is), never an edit of an old one.
#include <cstdint>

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

namespace cher {
namespace {

template <typename Lcm>
uint64_t Fingerprint() {
  return static_cast<uint64_t>(Lcm::getHash());
}

TEST(FingerprintTest, EveryTypeKeepsItsFingerprint) {
  EXPECT_EQ(Fingerprint<lcmt_transition_chunk>(), 0xec7d369268df50f2u);
  EXPECT_EQ(Fingerprint<lcmt_image_transition_chunk>(), 0x99c4869fd5998707u);
  EXPECT_EQ(Fingerprint<lcmt_weights_fragment>(), 0xcad8df1911b8ffffu);
  EXPECT_EQ(Fingerprint<lcmt_episode_summary>(), 0x8dc1582f0dfa0825u);
  EXPECT_EQ(Fingerprint<lcmt_metrics>(), 0xd6bf98ad9eae02eeu);
  EXPECT_EQ(Fingerprint<lcmt_heartbeat>(), 0xa35cc2ead0574debu);
  EXPECT_EQ(Fingerprint<lcmt_control>(), 0x073c6c1c2a22c587u);
  EXPECT_EQ(Fingerprint<lcmt_ingest_record>(), 0xcd66df3695487f51u);
  EXPECT_EQ(Fingerprint<lcmt_config>(), 0x12010a90ba7d9a09u);
}

}  // namespace
}  // namespace cher
