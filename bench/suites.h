#pragma once
/// @file
/// The benchmark suites cher-bench knows. A suite is one file bench/<name>_suite.cc defining its
/// function; adding one is its declaration here plus one line in main.cc's table.

#include <string>
#include <vector>

#include "bench/bench_row.h"

namespace cher::bench {

/// The NN core: actor inference, critic and actor forward+backward+Adam (bench/nn_suite.cc).
std::vector<BenchRow> RunNnSuite(const BenchOptions& options);

/// The learning core: one worker TD3 update and one manager CHER update at batch 128, Ant shapes
/// (bench/learner_suite.cc).
std::vector<BenchRow> RunLearnerSuite(const BenchOptions& options);

/// How far the Ant worker's products are from double-precision sums at bf16 and at fp32, layer
/// by layer at batch 128 and 256, and a trained worker critic's Q and TD error on a replay batch
/// at bf16 against fp32 (bench/precision_suite.cc). Rows only where the CPU runs bf16.
std::vector<BenchRow> RunPrecisionSuite(const BenchOptions& options);

/// What rewriting a network's parameters costs right after another core read them, and again
/// from this core's own cache (rows `<prefix>shared_params_rewrite_320KiB` and
/// `<prefix>local_params_rewrite_320KiB`, µs): the cost of a line moving between this machine's
/// cores, on which every 2-thread figure depends (bench/learner_suite.cc). Needs 2 CPUs.
void AddParamsRewriteRows(const std::string& prefix, std::vector<BenchRow>* rows);

/// Environment step rates beside the bare simulator doing the same work: the MuJoCo tasks
/// (bench/mujoco_suite.cc) then Ring Road and Highway (bench/traffic_suite.cc).
std::vector<BenchRow> RunEnvsSuite(const BenchOptions& options);
std::vector<BenchRow> RunMujocoSuite(const BenchOptions& options);
std::vector<BenchRow> RunTrafficSuite(const BenchOptions& options);

/// LCM between real processes: chunk traffic from 1, 2 and 4 publishers into the learner's inbox,
/// and weights broadcast latency (bench/transport_suite.cc). Needs a multicast route.
std::vector<BenchRow> RunTransportSuite(const BenchOptions& options);

/// LCM between the hosts of tests/net_hosts.sh at 0, 1, 5 and 20 % frame loss in their switch:
/// Ant Maze chunk traffic and what is lost of it, and the weights broadcast a LAN run sends, as
/// actors on the other hosts receive it (bench/lan_suite.cc). Needs those hosts (root); `all`
/// leaves it out, `bench/run BUILD lan` makes them.
std::vector<BenchRow> RunLanSuite(const BenchOptions& options);

/// Encoding and safely decoding an Ant Maze chunk and a weights fragment, beside lcm-gen's
/// generated coder on the same bytes (bench/codec_suite.cc).
std::vector<BenchRow> RunCodecSuite(const BenchOptions& options);

/// Whole runs of real processes beside the in-process driver and the learner alone, and one actor
/// beside the bare environment loop; 2-actor runs at 2 learner threads beside 1, and at bf16
/// beside fp32 (bench/e2e_suite.cc). Needs a multicast route.
std::vector<BenchRow> RunE2eSuite(const BenchOptions& options);

}  // namespace cher::bench
