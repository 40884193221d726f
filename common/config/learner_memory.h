#pragma once
/// @file
/// What a run's learner will hold in memory, estimated from its resolved config before anything is
/// allocated, and the check that refuses a run the machine cannot hold (instead of the kernel's
/// OOM killer ending the learner, and the coordinator restarting it into the same wall).

#include <cstdint>
#include <string>

#include "common/config/run_config.h"

namespace cher::config {

/// The learner's memory by part, in bytes (EstimateLearnerMemory).
struct LearnerMemory {
  /// The replay (rl::HierarchicalReplay): per stored step 2·obs + 2·context + goal + action + 2
  /// floats and 3 flag bytes; per meta-period its length and two frames (visual tasks).
  double replay = 0;
  /// What a checkpoint holds while it is written: the core's bytes (the replay when
  /// learner.checkpoint_replay, every network's parameters and Adam moments) in the stream, its
  /// copy and the encoded file, up to kCheckpointCopies at once.
  double checkpoint = 0;
  double checkpoint_replay = 0;  ///< the part of `checkpoint` that is the replay's
  /// Both levels' TD3 networks (actor, twin critics and the three targets): each holds its
  /// parameters, gradients and packed weights (forward and transposed), and the three trained
  /// ones Adam's two moments.
  double networks = 0;
  double worker_networks = 0;  ///< the worker level's part of `networks`
  /// Per sampled column: the batches (worker, manager, HAC's doubled one), the core's and TD3's
  /// workspaces and every network's cached activations, deltas and outputs (the image encoder's
  /// im2col columns included), times algo.batch_size.
  double batches = 0;
  /// Chunks in flight between the actors and the updates: the credit lets each actor run
  /// credit_steps + one chunk ahead, and learner.ingest_queue bounds them all.
  double ingest = 0;
  /// The process itself: code, libraries, LCM's receive buffer, the journal, allocator slack.
  double process = 0;

  double total() const { return replay + checkpoint + networks + batches + ingest + process; }
  /// The key whose parts weigh most ("algo.buffer_transitions", "algo.batch_size",
  /// "algo.worker.hidden", "algo.manager.hidden" or "learner.credit_steps"), and what of
  /// total() it accounts for.
  std::string dominant_key() const;
  double dominant_bytes() const;
};

/// Copies of the checkpoint's core bytes alive at once while it is written.
inline constexpr double kCheckpointCopies = 4;
/// LearnerMemory::process, rounded up: campaign row 7's ant-four-rooms learners (the shipped
/// settings) stayed at 126 MiB resident between checkpoints, some 33 MiB beyond their replay,
/// networks and batches.
inline constexpr double kLearnerProcessBytes = 64.0 * (1 << 20);

/// The estimate for `config`, whose [task] is filled (Resolve). Its replay, networks and batches
/// are the sizes LearnerCore allocates (checked against the allocator's count in
/// tests/common/config/learner_memory_test.cc: within 8 to 20 %, the test allows 30 %). The
/// shipped ant-maze config comes to 0.45 GiB (0.30 GiB of it the checkpoint's transient copies;
/// its campaign peers peaked at 0.42 GiB resident), visual-ant-maze's to 1.3 GiB (0.77 GiB of
/// checkpoint copies, 0.29 GiB of the six manager encoders' im2col columns).
/// @throws cher::Error when the config has no [task].
LearnerMemory EstimateLearnerMemory(const RunConfig& config);

/// The memory this process may use: /proc/meminfo's MemTotal, or its cgroup's memory.max when
/// that is lower (a batch allocation); INT64_MAX when neither can be read.
int64_t MachineMemoryBytes();

/// @throws cher::Error, naming `source`, the estimate in GiB, the key that weighs most and its
/// value, when EstimateLearnerMemory(config).total() exceeds `limit_bytes`.
void CheckLearnerMemory(const RunConfig& config, int64_t limit_bytes,
                        const std::string& source = "resolved config");

}  // namespace cher::config
