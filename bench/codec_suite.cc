// The codec suite: encoding and safely decoding one Ant Maze transition chunk and one full
// weights fragment, beside lcm-gen's generated coder doing the same bytes. Ours decodes through
// the whole safe path (the wire walk, the decoder into flat vectors, the checks); lcm-gen's
// reference only decodes, into its nested rows, and checks nothing.
#include <cstdio>
#include <vector>

#include "bench/ant_maze_messages.h"
#include "bench/suites.h"
#include "bench/timing.h"
#include "cher/lcmt_transition_chunk.hpp"
#include "cher/lcmt_weights_fragment.hpp"
#include "common/rl/learner_core.h"
#include "common/transport/codec.h"
#include "common/transport/weights.h"
#include "common/util/check.h"

namespace cher::bench {
namespace {

namespace t = cher::transport;

// times our Encode and Decode of `message` and lcm-gen's encode and decode of the same bytes
template <typename Plain, typename Lcm>
void CodecRows(const Plain& message, const t::Expectations& expect, const std::string& name,
               const BenchOptions& options, std::vector<BenchRow>* rows) {
  const std::vector<uint8_t> bytes = t::Encode(message);
  Lcm generated;
  CHER_THROW_UNLESS(generated.decode(bytes.data(), 0, static_cast<int>(bytes.size())) ==
                        static_cast<int>(bytes.size()),
                    "lcm-gen's decoder refused our ", name);
  const double ours_encode =
      MedianSecondsPerCall(options, [&] { DoNotOptimize(t::Encode(message).size()); });
  // into a buffer of its own each time, as a message to publish is
  const double lcm_encode = MedianSecondsPerCall(options, [&] {
    std::vector<uint8_t> out(static_cast<size_t>(generated.getEncodedSize()));
    DoNotOptimize(generated.encode(out.data(), 0, static_cast<int>(out.size())));
  });
  const double ours_decode = MedianSecondsPerCall(options, [&] {
    const t::Decoded<Plain> decoded = t::Decode<Plain>(bytes, expect);
    CHER_DEMAND(decoded.ok());
  });
  const double lcm_decode = MedianSecondsPerCall(options, [&] {
    Lcm fresh;
    DoNotOptimize(fresh.decode(bytes.data(), 0, static_cast<int>(bytes.size())));
  });
  rows->push_back({"codec_encode_us_" + name, 1e6 * ours_encode, 1e6 * lcm_encode, Unit::kUs});
  rows->push_back({"codec_decode_us_" + name, 1e6 * ours_decode, 1e6 * lcm_decode, Unit::kUs});
  rows->push_back(
      {"codec_bytes_" + name, static_cast<double>(bytes.size()), std::nullopt, Unit::kBytes});
}

}  // namespace

std::vector<BenchRow> RunCodecSuite(const BenchOptions& options) {
  const config::RunConfig config = AntMazeConfig("bench-codec-s0-000000");
  std::vector<BenchRow> rows;
  const TransitionChunk chunk = PrototypeChunk(config);
  t::Expectations expect;
  expect.run_id = chunk.run_id;
  expect.dims =
      t::ExpectedDims{chunk.obs_dim, chunk.context_dim, chunk.goal_dim, chunk.action_dim, 0};
  std::fprintf(stderr, "cher-bench codec: an Ant Maze chunk of %d steps\n", chunk.num_steps);
  CodecRows<TransitionChunk, cher::lcmt_transition_chunk>(chunk, expect, "ant-maze_chunk", options,
                                                          &rows);

  // the first fragment of the Ant Maze CHER policy: a full 60 000-byte payload
  rl::LearnerCore core(config.algo, config::TaskOf(config));
  WeightsVersion weights = core.PolicyWeights();
  weights.learner_incarnation = 1;
  weights.version = 1;
  const std::vector<WeightsFragment> fragments = t::SplitWeights(weights, chunk.run_id, 1);
  std::fprintf(stderr, "cher-bench codec: a weights fragment of %zu payload bytes\n",
               fragments.front().payload.size());
  CodecRows<WeightsFragment, cher::lcmt_weights_fragment>(fragments.front(), expect,
                                                          "weights_fragment", options, &rows);
  return rows;
}

}  // namespace cher::bench
