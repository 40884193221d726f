// Counts what encoding and decoding a transition chunk costs in heap allocations and bytes: the
// chunk path copies each array once on each side, whatever the number of steps, and never builds
// one heap row per step.
#include <cstddef>
#include <iostream>
#include <vector>

#include <gtest/gtest.h>

#include "common/transport/codec.h"
#include "tests/common/transport/alloc_probe.h"
#include "tests/common/transport/sample_messages.h"

namespace cher::transport {
namespace {

using testing::AllocProbe;

// the dimensions of an ant-maze chunk (DESIGN.md §8), two named extras
constexpr ExpectedDims kAntDims{31, 3, 15, 8};

TransitionChunk ChunkOf(int steps) {
  Rng rng(21);
  TransitionChunk chunk = testing::RandomChunk(rng, kAntDims, 1);
  chunk.info_names = {"success", "distance"};
  chunk.Resize(steps, 2);
  return chunk;
}

struct Cost {
  size_t allocations = 0;
  size_t bytes = 0;
};

Cost EncodeCost(const TransitionChunk& chunk) {
  AllocProbe probe;
  const std::vector<uint8_t> bytes = Encode(chunk);
  return {probe.count(), probe.total()};
}

Cost DecodeCost(const std::vector<uint8_t>& bytes, const Expectations& expect) {
  AllocProbe probe;
  const Decoded<TransitionChunk> decoded = Decode<TransitionChunk>(bytes, expect);
  EXPECT_TRUE(decoded.ok()) << decoded.error().message;
  return {probe.count(), probe.total()};
}

TEST(ChunkCopiesTest, EachSideCopiesEveryArrayOnceWhateverTheSteps) {
  Expectations expect = testing::TestExpectations();
  expect.dims = kAntDims;
  for (const int steps : {10, 100}) {
    const TransitionChunk chunk = ChunkOf(steps);
    const std::vector<uint8_t> bytes = Encode(chunk);
    const Cost encode = EncodeCost(chunk);
    const Cost decode = DecodeCost(bytes, expect);
    std::cout << "chunk of " << steps << " steps, " << bytes.size() << " bytes: encode "
              << encode.allocations << " allocations " << encode.bytes << " bytes, decode "
              << decode.allocations << " allocations " << decode.bytes << " bytes\n";
    // encode: the output buffer only
    EXPECT_EQ(encode.allocations, 1u);
    EXPECT_EQ(encode.bytes, bytes.size());
    // decode: one buffer per array and string of the chunk, nothing per step; the values land
    // once, so the bytes allocated stay within the encoding's own size plus the strings
    EXPECT_LE(decode.allocations, 24u);
    EXPECT_LE(decode.bytes, bytes.size() + 512);
  }
}

}  // namespace
}  // namespace cher::transport
