// cher-bench transport: real LCM (udpm on loopback) between real processes.
// * Actors at full speed: cher-coordinator runs of 1, 2 and 4 cher-actor processes against a
//   cher-learner that ingests every chunk but never updates (no eval actor either): chunk
//   messages/s, MB/s and loss learner-side, and the single actor's steps/s beside the bare
//   environment loop.
// * Capacity: 1, 2 and 4 processes publishing Ant Maze chunks as fast as they can encode them,
//   into the learner's own receiving side (learner::Inbox: LCM thread, checks before decoding,
//   bounded queue). Offered beyond what the receiver drains, UDP drops: the loss says how much.
// * Weights: versions of the real Ant Maze policy size from the learner's paced sender into an
//   actor-side reassembler that applies each between environment steps, as cher-actor does.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "bench/ant_maze_messages.h"
#include "bench/bench_runs.h"
#include "bench/child_process.h"
#include "bench/chunk_traffic.h"
#include "bench/suites.h"
#include "bench/timing.h"
#include "bench/weights_receiver.h"
#include "common/config/run_config.h"
#include "common/envs/registry.h"
#include "common/rl/learner_core.h"
#include "common/rl/policy.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/transport/lcm_transport.h"
#include "common/transport/weights.h"
#include "common/util/check.h"
#include "common/util/process.h"
#include "learner/inbox.h"

namespace cher::bench {
namespace {

namespace t = cher::transport;
using Clock = std::chrono::steady_clock;

// Host-local multicast on a port of its own, with the receive buffer every run URL asks for.
constexpr char kUrl[] = "udpm://239.255.76.67:7690?ttl=0&recv_buf_size=8388608";
constexpr char kRunId[] = "bench-transport-s0-000000";
constexpr double kPublishSeconds = 2.0;
constexpr int kWeightsVersions = 200;
constexpr std::chrono::milliseconds kWeightsPeriod{25};

// Child: publishes chunks as actor `actor_id` as fast as it can for kPublishSeconds once told to
// go, then reports how many it sent.
int PublishFlatOut(int actor_id, const TransitionChunk& chunk, int from_parent, int to_parent) {
  t::LcmTransport lcm(kUrl);
  WriteAll(to_parent, "ready\n");
  ReadLineFrom(from_parent);  // go
  const int64_t sent = PublishChunks(lcm, kRunId, chunk, actor_id, kPublishSeconds, 0.0);
  WriteAll(to_parent, std::to_string(sent) + "\n");
  return 0;
}

struct ChunkTraffic {
  int64_t sent = 0, received = 0, bytes = 0, overflow = 0, rejected = 0;
  double seconds = 0.0;
};

ChunkTraffic MeasureChunkTraffic(const TransitionChunk& prototype, int actors) {
  std::vector<std::unique_ptr<ForkedChild>> children;
  for (int a = 0; a < actors; ++a) {
    children.push_back(std::make_unique<ForkedChild>(
        [&prototype, a](int in, int out) { return PublishFlatOut(a, prototype, in, out); }));
  }
  for (auto& child : children) {
    CHER_THROW_UNLESS(child->ReadLine() == "ready", "a chunk publisher did not start");
  }
  t::LcmTransport lcm(kUrl);
  const auto inbox = StartInbox(&lcm, kRunId, prototype);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the subscription is live
  for (auto& child : children) child->Send("go\n");
  // until the publishers are done and nothing more arrives for 300 ms
  const ChunkArrivals arrivals = DrainChunks(*inbox, kPublishSeconds, 300);
  inbox->Stop();
  ChunkTraffic traffic;
  traffic.received = arrivals.received;
  traffic.bytes = arrivals.bytes;
  traffic.seconds = arrivals.seconds;
  for (auto& child : children) {
    traffic.sent += std::stoll(child->ReadLine());
    CHER_THROW_UNLESS(child->Wait() == 0, "a chunk publisher failed");
  }
  const learner::InboxCounters counters = inbox->counters();
  traffic.overflow = counters.overflow;
  traffic.rejected = counters.unattributed.total();
  for (const auto& [who, counts] : counters.by_actor) traffic.rejected += counts.total();
  CHER_THROW_UNLESS(arrivals.out_of_order == 0 && traffic.rejected == 0,
                    "chunk traffic: ", arrivals.out_of_order, " chunks out of order, ",
                    traffic.rejected, " rejected");
  return traffic;
}

// The bare environment loop: steps with uniform random actions, resetting at episode ends.
double BareLoopStepsPerS(const std::string& env_name, const BenchOptions& options) {
  const auto env = envs::MakeEnvironment(env_name, envs::EnvOptions{});
  const envs::EnvSpec& spec = env->spec();
  envs::Observation obs = envs::Observation::For(spec);
  std::vector<double> action(spec.action_dim());
  Rng rng(5);
  env->Reset(rng.NextU64(), &obs);
  const double seconds = MedianSecondsPerCall(options, [&] {
    for (size_t i = 0; i < action.size(); ++i) {
      action[i] = rng.Uniform(spec.action_low[i], spec.action_high[i]);
    }
    const envs::StepOutcome out = env->Step(action, &obs);
    if (out.done || out.truncated) env->Reset(rng.NextU64(), &obs);
  });
  return 1.0 / seconds;
}

// Real actors at full speed on `env`: rows of chunk traffic, and for one actor its step rate
// beside the bare loop.
void FullSpeedActors(const std::string& env, int64_t steps_per_actor, const BenchOptions& options,
                     std::vector<BenchRow>* rows) {
  // the learner only ingests (no updates, no evaluation); flow control stays on, with a window
  // ten times the training default so that the round trip of the credit never holds back a fast
  // actor, while a learner short of CPU still holds actors back instead of dropping their chunks
  const std::vector<std::string> unthrottled = {"eval.enabled=false", "exploration.random_steps=0",
                                                "algo.learning_starts=1000000000",
                                                "learner.credit_steps=2000"};
  ScratchDir scratch;
  for (int actors : {1, 2, 4}) {
    const int64_t steps = steps_per_actor * actors;
    std::fprintf(stderr, "cher-bench transport: %d %s actor(s) at full speed, %lld steps\n", actors,
                 env.c_str(), static_cast<long long>(steps));
    const auto run =
        Train(scratch.path() / std::to_string(actors), env, actors, steps, unthrottled);
    const RunRates rates = WindowRates(run, steps, 0.2);
    const config::RunConfig config = config::LoadRunConfig((run / "config.toml").string());
    const double chunk_steps = config.actor.chunk_steps;
    const double chunk_bytes = static_cast<double>(t::Encode(PrototypeChunk(config)).size());
    const ChunkCounts chunks = ChunkCountsOf(run);
    const std::string name = "_" + env + "_" + std::to_string(actors) + "actors";
    rows->push_back(
        {"chunk_msgs_per_s" + name, rates.steps_per_s / chunk_steps, std::nullopt, Unit::kPerS});
    rows->push_back({"chunk_mb_per_s" + name, rates.steps_per_s / chunk_steps * chunk_bytes / 1e6,
                     std::nullopt, Unit::kPerS});
    rows->push_back({"chunk_loss_pct" + name,
                     100.0 * chunks.lost / static_cast<double>(chunks.received + chunks.lost),
                     std::nullopt, Unit::kPct});
    if (actors == 1) {
      const double bare = BareLoopStepsPerS(env, options);
      if (env == "point-maze") {
        // a step this cheap is better read as its cost
        rows->push_back(
            {"actor_point-maze_us_per_step", 1e6 / rates.steps_per_s, 1e6 / bare, Unit::kUs});
      } else {
        rows->push_back({"actor_" + env + "_steps_per_s", rates.steps_per_s, bare, Unit::kPerS});
      }
    }
  }
}

}  // namespace

std::vector<BenchRow> RunTransportSuite(const BenchOptions& options) {
  const config::RunConfig config = AntMazeConfig(kRunId);
  const TransitionChunk prototype = PrototypeChunk(config);
  const size_t chunk_bytes = t::Encode(prototype).size();
  std::vector<BenchRow> rows;
  FullSpeedActors("ant-maze", 10000, options, &rows);
  FullSpeedActors("point-maze", 100000, options, &rows);

  rows.push_back(
      {"chunk_bytes_ant-maze", static_cast<double>(chunk_bytes), std::nullopt, Unit::kBytes});
  for (int publishers : {1, 2, 4}) {
    std::fprintf(stderr, "cher-bench transport: %d publisher process(es), %.0f s, %zu B chunks\n",
                 publishers, kPublishSeconds, chunk_bytes);
    const ChunkTraffic traffic = MeasureChunkTraffic(prototype, publishers);
    // (built from a named count: GCC 12 warns falsely of an overlapping copy in "_" + to_string)
    const std::string count = std::to_string(publishers);
    const std::string suffix = "_" + count + "publishers";
    const double lost = static_cast<double>(traffic.sent - traffic.received);
    std::fprintf(stderr, "  sent %lld, received %lld, queue overflow %lld\n",
                 static_cast<long long>(traffic.sent), static_cast<long long>(traffic.received),
                 static_cast<long long>(traffic.overflow));
    rows.push_back({"capacity_msgs_per_s" + suffix, traffic.received / traffic.seconds,
                    std::nullopt, Unit::kPerS});
    rows.push_back({"capacity_mb_per_s" + suffix, traffic.bytes / traffic.seconds / 1e6,
                    std::nullopt, Unit::kPerS});
    rows.push_back({"capacity_offered_msgs_per_s" + suffix, traffic.sent / kPublishSeconds,
                    std::nullopt, Unit::kPerS});
    rows.push_back({"capacity_loss_pct" + suffix, 100.0 * lost / static_cast<double>(traffic.sent),
                    std::nullopt, Unit::kPct});
  }

  std::fprintf(stderr, "cher-bench transport: %d weights versions every %lld ms\n",
               kWeightsVersions, static_cast<long long>(kWeightsPeriod.count()));
  ForkedChild receiver([&config](int, int out) {
    const WeightsReceipts receipts =
        ReceiveWeights(config, kUrl, kWeightsVersions, 30.0, [out] { WriteAll(out, "ready\n"); });
    WriteAll(out, ToLine(receipts) + "\n");
    return 0;
  });
  CHER_THROW_UNLESS(receiver.ReadLine() == "ready", "the weights receiver did not start");
  rl::LearnerCore core(config.algo, config::TaskOf(config));
  WeightsVersion weights = core.PolicyWeights();
  weights.learner_incarnation = 1;
  t::LcmTransport lcm(kUrl);
  const std::string channel = t::ChannelName(kRunId, t::Stream::kWeights);
  size_t weights_bytes = 0;
  auto next_send = Clock::now();
  for (int v = 1; v <= kWeightsVersions; ++v) {
    std::this_thread::sleep_until(next_send);
    next_send += kWeightsPeriod;
    weights.version = v;
    const auto fragments = t::SplitWeights(weights, kRunId, NowUtime());
    weights_bytes = static_cast<size_t>(fragments.front().total_bytes);
    t::PublishFragments(lcm, channel, fragments);
  }
  const std::vector<int64_t> latencies = Latencies(FromLine(receiver.ReadLine()));
  CHER_THROW_UNLESS(receiver.Wait() == 0, "the weights receiver failed");
  std::fprintf(stderr, "  %zu of %d versions applied\n", latencies.size(), kWeightsVersions);
  rows.push_back(
      {"weights_bytes_ant-maze", static_cast<double>(weights_bytes), std::nullopt, Unit::kBytes});
  rows.push_back({"weights_applied_pct", 100.0 * latencies.size() / kWeightsVersions, std::nullopt,
                  Unit::kPct});
  rows.push_back(
      {"weights_latency_p50_ms", Percentile(latencies, 0.50) / 1e3, std::nullopt, Unit::kMs});
  rows.push_back(
      {"weights_latency_p99_ms", Percentile(latencies, 0.99) / 1e3, std::nullopt, Unit::kMs});
  return rows;
}

}  // namespace cher::bench
