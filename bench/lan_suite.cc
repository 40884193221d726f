// cher-bench lan: LCM between the hosts of tests/net_hosts.sh (a learner host and two actor hosts
// on one bridge, ttl=1), with 0, 1, 5 and 20 % of the frames the bridge forwards lost at random
// (an nftables rule in the switch's namespace, as tests/multi_host_learning.sh --loss adds):
// * Chunks: one publisher on each actor host sends Ant Maze chunks at a fixed rate, encoded as
//   cher-actor encodes them, into the learner's inbox on the learner host. Rows: chunks received
//   a second, the share lost as the learner counts it (gaps in each actor's seq), and the share
//   the frames the rule dropped predict (a chunk is a datagram of several IP fragments, lost when
//   any one is).
// * Weights: the learner's Broadcaster on the learner host, on a ttl=1 Ant Maze config (so its
//   fragments and resend copies are those a LAN run sends), publishes a new version every 500 ms
//   and resends every learner.weights_resend_s, as a learner does; an actor-side receiver on each
//   actor host steps Ant Maze and applies each completed version between steps. Rows: the share
//   of versions each receiver applied, publish → applied p50/p99 over those, and how many
//   versions behind the newest published each acted (mean over its acting time).
// bench/run BUILD lan runs it inside tests/net_hosts.sh; alone it says how to.
#include <fcntl.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bench/ant_maze_messages.h"
#include "bench/child_process.h"
#include "bench/chunk_traffic.h"
#include "bench/suites.h"
#include "bench/weights_receiver.h"
#include "common/rl/learner_core.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/transport/frame_fit.h"
#include "common/transport/lcm_transport.h"
#include "common/transport/weights.h"
#include "common/util/check.h"
#include "common/util/process.h"
#include "learner/broadcaster.h"
#include "learner/inbox.h"

namespace cher::bench {
namespace {

namespace t = cher::transport;
using Clock = std::chrono::steady_clock;

// A port of its own; the hosts are the suite's alone.
constexpr char kLanUrl[] = "udpm://239.255.76.67:7692?ttl=1&recv_buf_size=8388608";
constexpr char kRunId[] = "bench-lan-s0-000000";
constexpr int kLossPercents[] = {0, 1, 5, 20};
constexpr double kChunkSeconds = 3.0;
constexpr int kChunksPerSecondPerHost = 200;  // of one frame each: about an Ant Maze actor's rate
constexpr double kWeightsSeconds = 20.0;
constexpr std::chrono::milliseconds kVersionPeriod{500};
// IPv4 carries 1480 bytes of a UDP datagram (its 8-byte header included) in each 1500-byte frame
constexpr int64_t kIpPayloadPerFrame = 1480;

// The namespaces of tests/net_hosts.sh's hosts.
struct Lan {
  std::string learner, switch_ns, actors[2];
};

std::string Env(const char* name) {
  const char* value = std::getenv(name);
  return value == nullptr ? "" : value;
}

Lan HostsOrThrow() {
  const Lan lan{Env("CHER_HOST_LEARNER"),
                Env("CHER_HOST_SWITCH"),
                {Env("CHER_HOST_ACTOR_A"), Env("CHER_HOST_ACTOR_B")}};
  CHER_THROW_UNLESS(!lan.learner.empty() && !lan.switch_ns.empty() && !lan.actors[0].empty() &&
                        !lan.actors[1].empty(),
                    "cher-bench lan runs on the hosts of tests/net_hosts.sh (as root): "
                    "`bench/run BUILD lan` starts it there");
  return lan;
}

// Moves the calling process, a forked child that has no thread yet, onto host `ns`: the sockets
// it opens from now on are that host's.
void EnterHost(const std::string& ns) {
  const std::string path = "/run/netns/" + ns;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  CHER_THROW_UNLESS(fd >= 0, "cannot open ", path, ": ", t::ErrnoText(errno));
  const int entered = ::setns(fd, CLONE_NEWNET);
  const int error = errno;
  ::close(fd);
  CHER_THROW_UNLESS(entered == 0, "cannot enter host ", ns, ": ", t::ErrnoText(error));
}

// nftables in the switch's namespace.
std::string Nft(const Lan& lan) { return "ip netns exec " + lan.switch_ns + " nft "; }

// (Re)places the rule losing `percent` % of the frames the switch forwards, its counters at 0.
void SetLoss(const Lan& lan, int percent) {
  std::system((Nft(lan) + "delete table bridge cher_bench_loss 2>/dev/null").c_str());
  const std::string nft = Nft(lan);
  const std::string command =
      nft + "add table bridge cher_bench_loss && " + nft +
      "add chain bridge cher_bench_loss forward '{ type filter hook forward priority 0; }' && " +
      nft + "add rule bridge cher_bench_loss forward counter && " + nft +
      "add rule bridge cher_bench_loss forward numgen random mod 100 lt " +
      std::to_string(percent) + " counter drop";
  CHER_THROW_UNLESS(std::system(command.c_str()) == 0,
                    "nft could not add the loss rule in the switch (Debian's nftables)");
}

struct Frames {
  int64_t seen = 0, dropped = 0;
};

// The frames the switch's rule saw and dropped since SetLoss.
Frames FramesSinceSet(const Lan& lan) {
  const std::string command = Nft(lan) + "list chain bridge cher_bench_loss forward";
  std::FILE* pipe = ::popen(command.c_str(), "r");
  CHER_THROW_UNLESS(pipe != nullptr, "cannot run ", command);
  std::string text;
  char buffer[512];
  while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) text += buffer;
  ::pclose(pipe);
  std::vector<int64_t> counts;
  const std::regex counter("counter packets ([0-9]+)");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), counter);
       it != std::sregex_iterator(); ++it) {
    counts.push_back(std::stoll((*it)[1].str()));
  }
  CHER_THROW_UNLESS(counts.size() == 2, "the switch's loss rule has ", counts.size(),
                    " counters, expected 2:\n", text);
  return {counts[0], counts[1]};
}

struct ChunkTraffic {
  int64_t sent = 0, received = 0, gaps = 0;
  int64_t reassembly_fails = 0;  // the learner host's kernel: datagrams it gave up reassembling
};

// The IPv4 counter `name` of this process's network namespace (/proc/self/net/snmp).
int64_t IpCounter(const std::string& name) {
  std::ifstream in("/proc/self/net/snmp");
  std::string names, values;
  while (std::getline(in, names) && std::getline(in, values)) {
    if (names.rfind("Ip: ", 0) != 0) continue;
    std::istringstream n(names), v(values);
    for (std::string field, value; n >> field && v >> value;) {
      if (field == name) return std::stoll(value);
    }
  }
  CHER_THROW_UNLESS(false, "/proc/self/net/snmp has no Ip counter ", name);
}

// Child on an actor host: publishes chunks as actor `id` at kChunksPerSecondPerHost for
// kChunkSeconds once told to go, then reports how many it sent.
int PublishPaced(const Lan& lan, int id, const TransitionChunk& chunk, int from_parent,
                 int to_parent) {
  EnterHost(lan.actors[id]);
  t::LcmTransport lcm(kLanUrl);
  WriteAll(to_parent, "ready\n");
  ReadLineFrom(from_parent);
  const int64_t sent =
      PublishChunks(lcm, kRunId, chunk, id, kChunkSeconds, kChunksPerSecondPerHost);
  WriteAll(to_parent, std::to_string(sent) + "\n");
  return 0;
}

// Child on the learner host: takes chunks through the learner's inbox once told to go, until
// the publishers are done and nothing more arrives for 500 ms; reports what came, the gaps in
// each actor's seq (the learner's count of lost chunks) and the reassemblies its kernel failed.
int ReceiveChunks(const Lan& lan, const TransitionChunk& prototype, int from_parent,
                  int to_parent) {
  EnterHost(lan.learner);
  t::LcmTransport lcm(kLanUrl);
  const auto inbox = StartInbox(&lcm, kRunId, prototype);
  WriteAll(to_parent, "ready\n");
  ReadLineFrom(from_parent);
  const int64_t fails_before = IpCounter("ReasmFails");
  const ChunkArrivals arrivals = DrainChunks(*inbox, kChunkSeconds, 500);
  inbox->Stop();
  WriteAll(to_parent, std::to_string(arrivals.received) + " " + std::to_string(arrivals.gaps) +
                          " " + std::to_string(IpCounter("ReasmFails") - fails_before) + "\n");
  return 0;
}

ChunkTraffic MeasureChunks(const Lan& lan, const TransitionChunk& prototype) {
  ForkedChild receiver([&](int in, int out) { return ReceiveChunks(lan, prototype, in, out); });
  std::vector<std::unique_ptr<ForkedChild>> publishers;
  for (int id = 0; id < 2; ++id) {
    publishers.push_back(std::make_unique<ForkedChild>([&lan, &prototype, id](int in, int out) {
      return PublishPaced(lan, id, prototype, in, out);
    }));
  }
  CHER_THROW_UNLESS(receiver.ReadLine() == "ready", "the chunk receiver did not start");
  for (auto& p : publishers) {
    CHER_THROW_UNLESS(p->ReadLine() == "ready", "a chunk publisher did not start");
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the subscription is live
  receiver.Send("go\n");
  for (auto& p : publishers) p->Send("go\n");
  ChunkTraffic traffic;
  for (auto& p : publishers) {
    traffic.sent += std::stoll(p->ReadLine());
    CHER_THROW_UNLESS(p->Wait() == 0, "a chunk publisher failed");
  }
  const std::string line = receiver.ReadLine();
  CHER_THROW_UNLESS(std::sscanf(line.c_str(), "%ld %ld %ld", &traffic.received, &traffic.gaps,
                                &traffic.reassembly_fails) == 3,
                    "the chunk receiver said '", line, "'");
  CHER_THROW_UNLESS(receiver.Wait() == 0, "the chunk receiver failed");
  return traffic;
}

struct WeightsTraffic {
  std::vector<int64_t> published_utime;  // of version i + 1
  std::vector<WeightsReceipts> receipts;
  int64_t fragments = 0;
  int copies = 0;
};

// Child on the learner host: the learner's broadcast for kWeightsSeconds once told to go; reports
// the fragments a version takes, the copies a resend sends and each version's publish time.
int Broadcast(const Lan& lan, const config::RunConfig& config, int from_parent, int to_parent) {
  EnterHost(lan.learner);
  t::LcmTransport lcm(kLanUrl);
  rl::LearnerCore core(config.algo, config::TaskOf(config));
  const WeightsVersion policy = core.PolicyWeights();
  learner::Broadcaster broadcaster(config, /*incarnation=*/1, config::ConfigHash(config), &lcm,
                                   policy);
  WriteAll(to_parent, "ready\n");
  ReadLineFrom(from_parent);
  const auto start = Clock::now();
  const auto resend = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(config.learner.weights_resend_s));
  auto next_version = start, next_resend = start + resend;
  std::string times;
  while (Clock::now() < start + std::chrono::duration<double>(kWeightsSeconds)) {
    if (Clock::now() >= next_version) {
      times += " " + std::to_string(NowUtime());
      broadcaster.PublishWeights(policy, 0);
      next_version += kVersionPeriod;
    }
    if (Clock::now() >= next_resend) {
      broadcaster.ResendWeights();
      next_resend += resend;
    }
    std::this_thread::sleep_until(std::min(next_version, next_resend));
  }
  WriteAll(to_parent, std::to_string(broadcaster.fragments_per_version()) + " " +
                          std::to_string(broadcaster.resend_copies()) + times + "\n");
  return 0;
}

WeightsTraffic MeasureWeights(const Lan& lan, const config::RunConfig& config) {
  std::vector<std::unique_ptr<ForkedChild>> receivers;
  for (int id = 0; id < 2; ++id) {
    receivers.push_back(std::make_unique<ForkedChild>([&lan, &config, id](int in, int out) {
      EnterHost(lan.actors[id]);
      const WeightsReceipts receipts =
          ReceiveWeights(config, kLanUrl, INT_MAX, kWeightsSeconds + 3.0, [in, out] {
            WriteAll(out, "ready\n");
            ReadLineFrom(in);  // go
          });
      WriteAll(out, ToLine(receipts) + "\n");
      return 0;
    }));
  }
  ForkedChild broadcaster([&](int in, int out) { return Broadcast(lan, config, in, out); });
  for (auto& r : receivers) CHER_THROW_UNLESS(r->ReadLine() == "ready", "a receiver did not start");
  CHER_THROW_UNLESS(broadcaster.ReadLine() == "ready", "the broadcaster did not start");
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  for (auto& r : receivers) r->Send("go\n");
  broadcaster.Send("go\n");
  WeightsTraffic traffic;
  std::istringstream line(broadcaster.ReadLine());
  line >> traffic.fragments >> traffic.copies;
  for (int64_t utime = 0; line >> utime;) traffic.published_utime.push_back(utime);
  CHER_THROW_UNLESS(broadcaster.Wait() == 0 && !traffic.published_utime.empty(),
                    "the broadcaster failed");
  for (auto& r : receivers) {
    traffic.receipts.push_back(FromLine(r->ReadLine()));
    CHER_THROW_UNLESS(r->Wait() == 0, "a weights receiver failed");
  }
  return traffic;
}

// How many versions behind the newest published a receiver acted, mean over its samples taken
// while the broadcast ran.
double MeanStaleness(const WeightsTraffic& traffic, const WeightsReceipts& receipts) {
  double sum = 0.0;
  int64_t samples = 0;
  for (size_t i = 0; i < receipts.held_utime.size(); ++i) {
    const int64_t at = receipts.held_utime[i];
    if (at < traffic.published_utime.front() || at > traffic.published_utime.back()) continue;
    const auto newest = static_cast<int64_t>(
        std::upper_bound(traffic.published_utime.begin(), traffic.published_utime.end(), at) -
        traffic.published_utime.begin());
    sum += static_cast<double>(newest - receipts.held_version[i]);
    ++samples;
  }
  return samples == 0 ? NAN : sum / static_cast<double>(samples);
}

}  // namespace

std::vector<BenchRow> RunLanSuite(const BenchOptions&) {
  const Lan lan = HostsOrThrow();
  config::RunConfig config = AntMazeConfig(kRunId);
  config.run.lcm_url = kLanUrl;
  // chunks of the steps a LAN actor sends (cher-actor: transport::ChunkStepsForUrl)
  const std::string channel = t::ChannelName(kRunId, t::Stream::kTransitions);
  TransitionChunk header = PrototypeChunk(config);
  config.actor.chunk_steps =
      t::ChunkStepsForUrl(header, config.actor.chunk_steps, kLanUrl, channel);
  const TransitionChunk prototype = PrototypeChunk(config);
  const int64_t datagram =
      t::DatagramBytes(channel, static_cast<int64_t>(t::Encode(prototype).size()));
  const int64_t frames_per_chunk = (datagram + 8 + kIpPayloadPerFrame - 1) / kIpPayloadPerFrame;
  std::vector<BenchRow> rows;
  rows.push_back({"lan_chunk_steps_ant-maze", static_cast<double>(prototype.num_steps),
                  std::nullopt, Unit::kCount});
  rows.push_back({"lan_chunk_frames_ant-maze", static_cast<double>(frames_per_chunk), std::nullopt,
                  Unit::kCount});
  for (const int percent : kLossPercents) {
    const std::string at = "_" + std::to_string(percent) + "pct_loss";
    std::fprintf(stderr, "cher-bench lan: %d %% of frames lost in the switch\n", percent);
    SetLoss(lan, percent);
    const ChunkTraffic chunks = MeasureChunks(lan, prototype);
    const Frames chunk_frames = FramesSinceSet(lan);
    SetLoss(lan, percent);
    const WeightsTraffic weights = MeasureWeights(lan, config);
    const Frames weight_frames = FramesSinceSet(lan);
    const double dropped =
        static_cast<double>(chunk_frames.dropped + weight_frames.dropped) /
        static_cast<double>(std::max<int64_t>(1, chunk_frames.seen + weight_frames.seen));
    std::fprintf(stderr,
                 "  chunks: %ld sent, %ld received, %ld counted lost, %ld reassemblies failed; "
                 "frames dropped %ld of %ld; "
                 "weights: %zu versions of %ld fragments, %d copies a resend\n",
                 chunks.sent, chunks.received, chunks.gaps, chunks.reassembly_fails,
                 chunk_frames.dropped + weight_frames.dropped,
                 chunk_frames.seen + weight_frames.seen, weights.published_utime.size(),
                 weights.fragments, weights.copies);
    rows.push_back({"lan_frames_dropped_pct" + at, 100.0 * dropped, std::nullopt, Unit::kPct});
    rows.push_back({"lan_chunk_msgs_per_s" + at,
                    static_cast<double>(chunks.received) / kChunkSeconds, std::nullopt,
                    Unit::kPerS});
    rows.push_back({"lan_chunk_lost_pct" + at,
                    100.0 * static_cast<double>(chunks.gaps) / static_cast<double>(chunks.sent),
                    std::nullopt, Unit::kPct});
    rows.push_back({"lan_chunk_undelivered_pct" + at,
                    100.0 * static_cast<double>(chunks.sent - chunks.received) /
                        static_cast<double>(chunks.sent),
                    std::nullopt, Unit::kPct});
    rows.push_back({"lan_chunk_reassembly_fails" + at, static_cast<double>(chunks.reassembly_fails),
                    std::nullopt, Unit::kCount});
    rows.push_back({"lan_chunk_loss_from_frames_pct" + at,
                    100.0 * (1.0 - std::pow(1.0 - dropped, static_cast<double>(frames_per_chunk))),
                    std::nullopt, Unit::kPct});
    std::vector<int64_t> latencies;
    double applied = 0.0, staleness = 0.0;
    for (const WeightsReceipts& r : weights.receipts) {
      const std::vector<int64_t> mine = Latencies(r);
      latencies.insert(latencies.end(), mine.begin(), mine.end());
      applied += static_cast<double>(r.versions.size()) /
                 static_cast<double>(weights.published_utime.size());
      staleness += MeanStaleness(weights, r);
    }
    const auto receivers = static_cast<double>(weights.receipts.size());
    rows.push_back(
        {"lan_weights_applied_pct" + at, 100.0 * applied / receivers, std::nullopt, Unit::kPct});
    if (!latencies.empty()) {
      rows.push_back({"lan_weights_latency_p50_ms" + at, Percentile(latencies, 0.50) / 1e3,
                      std::nullopt, Unit::kMs});
      rows.push_back({"lan_weights_latency_p99_ms" + at, Percentile(latencies, 0.99) / 1e3,
                      std::nullopt, Unit::kMs});
    }
    rows.push_back(
        {"lan_weights_staleness_versions" + at, staleness / receivers, std::nullopt, Unit::kCount});
  }
  std::system((Nft(lan) + "delete table bridge cher_bench_loss 2>/dev/null").c_str());
  return rows;
}

}  // namespace cher::bench
