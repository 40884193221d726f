#pragma once
/// @file
/// A run's whole configuration, read from TOML and written back fully resolved into the run
/// directory (config.toml). Unknown keys, wrong types and impossible values are errors that name
/// the key and the file. The [task] section holds the environment's facts, so the learner knows
/// the task without linking a simulator.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/envs/env.h"
#include "common/rl/config.h"
#include "common/rl/learner_core.h"
#include "common/rl/policy.h"

namespace cher::config {

/// The default LCM URL: host-local multicast (ttl=0), with an 8 MiB receive buffer.
inline constexpr const char* kDefaultLcmUrl =
    "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608";

/// Bounds of the keys (Validate checks every numeric key against its range; these are the ones
/// other code shares or a reader may look up).
inline constexpr size_t kMaxPathChars = 4096;  ///< any string key (paths; PATH_MAX)
inline constexpr size_t kMaxNameChars = 64;    ///< names: run.env, run.algo, the task's names
inline constexpr size_t kMaxUrlChars = 512;    ///< run.lcm_url
inline constexpr size_t kMaxRunIdChars = 40;   ///< run.run_id (MakeRunId's ids fit)
/// run.seed: 32 bits, so that <env>-<algo>-s<seed>-<hex6> fits kMaxRunIdChars for every
/// environment and algorithm.
inline constexpr uint64_t kMaxSeed = 4'294'967'295;
/// algo.buffer_transitions and algo.batch_size: past any machine's memory (the smallest task's
/// transition takes 59 bytes, 10¹⁰ of them 550 GiB; an ant-maze batch column some 58 kB, 10⁶ of
/// them 54 GiB); the machine's own limit is CheckLearnerMemory's (learner_memory.h).
inline constexpr int64_t kMaxBufferTransitions = 10'000'000'000;
inline constexpr int kMaxBatchSize = 1'000'000;
inline constexpr size_t kMaxHiddenLayers = 16;  ///< algo.<level>.hidden
inline constexpr int kMaxWidth = 4096;  ///< a hidden layer's units (Mlp::Infer's stack scratch)
inline constexpr int kMaxHorizon = 1'000'000;   ///< env.horizon, task.horizon (steps)
inline constexpr int kMaxImageSide = 1024;      ///< task.image_height, task.image_width
inline constexpr int kMaxListValues = 100'000;  ///< a dimension or a list of the [task]
inline constexpr double kMaxTimeoutS = 86'400;  ///< the timeouts and intervals: a day
/// learner.threads (CheckLearnerThreads holds it to this machine's CPUs).
inline constexpr int kMaxLearnerThreads = 1024;
inline constexpr double kMaxAbsDelta = 1e12;  ///< |algo.delta|, as --delta allows

/// [run]: what to train and where it talks.
struct RunSection {
  std::string env = "point-maze";
  std::string algo = "cher";
  uint64_t seed = 0;
  int64_t steps = 100000;  ///< environment steps to train
  int actors = 2;          ///< training actors (the eval actor is extra)
  std::string run_id;      ///< <env>-<algo>-s<seed>-<hex6>, set by the coordinator
  std::string lcm_url = kDefaultLcmUrl;
};

/// [actor]: acting and publishing.
struct ActorSection {
  int chunk_steps = 50;  ///< steps per TRANSITIONS message
  double heartbeat_period_s = 1.0;
  double learner_timeout_s = 60.0;  ///< silent learner → actor exits (longer than a resume)
};

/// [learner]: ingestion, weights, checkpoints, logs and flow control.
struct LearnerSection {
  int64_t weights_every_updates = 250;  ///< publish weights every this many worker updates
  double weights_resend_s = 2.0;        ///< re-send the newest version this often
  /// Payload bytes of one weights fragment; 0 is "auto": 60 000 on a ttl=0 URL (one datagram on
  /// the host), one Ethernet frame's worth on ttl >= 1, where a datagram of several frames is
  /// lost whole when any of them is (transport::WeightsFragmentPayload).
  int weights_fragment_bytes = 0;
  /// Times each resend sends the newest version, back to back, so that an actor on a lossy link
  /// fills the holes its first copy left; 0 is "auto": 1 on a ttl=0 URL, 3 on ttl >= 1.
  int weights_resend_copies = 0;
  int64_t checkpoint_every_steps = 20000;
  bool checkpoint_replay = true;  ///< replay buffers inside checkpoints
  double log_interval_s = 5.0;    ///< progress.csv and METRICS cadence
  /// Steps an actor may run ahead of what the learner ingested from it: small, because data acted
  /// by stale weights is worth less, and large enough to keep the pipe full.
  int64_t credit_steps = 200;
  int ingest_queue = 4096;  ///< bounded queue between LCM thread and learner
  /// Once no training actor has been heard (a chunk or a heartbeat) for this long, the learner
  /// checkpoints and stops, exit 3 (resume the run once actors can reach it again); 0 waits for
  /// them however long (actors on other hosts may come back).
  double silent_actors_stop_s = 0.0;
  /// Threads the learner's products use (cher::nn::SetThreads); 0 is "auto" until the run's
  /// coordinator resolves it (AutoLearnerThreads), and config.toml records the number used.
  int threads = 0;
};

/// [nn]: how the learner's networks compute.
struct NnSection {
  /// "fp32", or "bf16": the dense products with bfloat16 operands and fp32 sums (AVX512_BF16;
  /// Resolve and a resume refuse it on a CPU without). Parsing sets algo.worker.precision and
  /// algo.manager.precision from it. The master weights, Adam and the actors' own inference stay
  /// fp32 either way.
  std::string precision = "fp32";
};

/// [eval]: the evaluation actor's budget.
struct EvalSection {
  bool enabled = true;
  int64_t every_steps = 10000;     ///< evaluate each time the learner passes this many steps
  int episodes = 10;               ///< episodes per evaluation target
  double stop_success = 0.0;       ///< end the run once an evaluation reaches this (0: never)
  double final_timeout_s = 120.0;  ///< how long the learner waits for the final evaluation
};

/// [cooperation]: where δ came from, when derived from an HRL reference (recorded, not used).
struct CooperationSection {
  std::optional<double> coop_ratio;   ///< ρ, δ = (1 − ρ)·J
  std::optional<double> reference_j;  ///< J of the reference runs
  std::string reference;              ///< the reference run or sweep directory
};

/// The whole configuration of one run.
struct RunConfig {
  RunSection run;
  envs::EnvOptions env;
  rl::RlConfig algo;
  rl::ExplorationConfig exploration;
  ActorSection actor;
  LearnerSection learner;
  NnSection nn;
  EvalSection eval;
  CooperationSection cooperation;
  /// The environment's facts ([task]); filled by Resolve, read by the learner.
  envs::EnvSpec task;
  bool lambda_set = false;  ///< whether algo.lambda was given (else the environment's default)
};

/// Parses TOML text; `source` names the file in errors. Missing keys keep their defaults.
/// @throws cher::Error naming the key and source on unknown keys, wrong types or bad values.
RunConfig ParseRunConfig(const std::string& text, const std::string& source);

/// Reads and parses a TOML file. @throws cher::Error when unreadable or invalid.
RunConfig LoadRunConfig(const std::string& path);

/// Applies the environment's facts and defaults: [task] from `spec`, reward scale, horizon and
/// the fixed-λ default where the config is silent, then checks that this machine can hold the
/// learner (CheckLearnerMemory against MachineMemoryBytes, learner_memory.h) and run its
/// nn.precision (nn::CheckPrecisionAvailable).
/// @throws cher::Error on impossible values, or a learner larger than the machine's memory.
void Resolve(const envs::EnvSpec& spec, RunConfig* config);

/// Checks every key against its range (finite; positive where zero means nothing; an upper bound
/// where a value would exhaust memory or time), string lengths, and cross-field rules (λ and δ
/// both set, credit below a chunk, ...), naming the key, the range and the value. Called by Parse
/// and Resolve. Nothing here depends on the machine: a config read anywhere passes or fails alike.
void Validate(const RunConfig& config, const std::string& source);

/// "relative" or "absolute", as `task.goal_mode` spells it.
const char* GoalModeName(envs::GoalMode mode);

/// The fully resolved TOML text: every default written out.
std::string ToToml(const RunConfig& config);

/// FNV-1a 64 of ToToml(config) without run_id: equal configs hash equal across processes.
int64_t ConfigHash(const RunConfig& config);

/// The learning core's view of the task in `config` (from [task]).
rl::TaskSpec TaskOf(const RunConfig& config);

/// An empty chunk of this run as its actors send one: run id, env name, config hash and the
/// task's four dimensions set; the actor, sequence, frames and steps are the caller's.
TransitionChunk ChunkHeaderOf(const RunConfig& config);

/// A fresh run id: <env>-<algo>-s<seed>-<6 random hex>.
std::string MakeRunId(const RunConfig& config, uint64_t random);

/// "auto" stops here: more threads have not been measured to pay for a batch of 128 (this
/// project's machine has 2 CPUs; `cher-bench learner --learner-threads 1,2,4,8` measures it
/// where they exist: docs/PERFORMANCE.md).
inline constexpr int kMaxAutoLearnerThreads = 4;

/// The learner threads "auto" gives when `concurrent_runs` runs share this process's CPUs (its
/// affinity mask, so a taskset or batch allocation is respected): the CPUs divided among the
/// runs, at least 1, at most kMaxAutoLearnerThreads.
int AutoLearnerThreads(int concurrent_runs = 1);

/// @throws cher::Error naming learner.threads and the CPUs available when it asks for more
/// threads than this process may run on.
void CheckLearnerThreads(const RunConfig& config);

/// The paper's grids (appendix D): fixed λ searched in [0.005, 0.01]; δ set at 25 %, 50 % or 75 %
/// of the HRL worker return, i.e. ρ in [0.25, 0.75].
inline constexpr double kPaperLambdaLow = 0.005;
inline constexpr double kPaperLambdaHigh = 0.01;
inline constexpr double kPaperCoopRatioLow = 0.25;
inline constexpr double kPaperCoopRatioHigh = 0.75;

/// One sentence for each cooperation setting of `config` outside the paper's grids (a fixed
/// CHER λ outside [0.005, 0.01], a ρ outside [0.25, 0.75]); empty when all are inside. Such a run
/// still runs — this is a research tool — but its log and report say so.
std::vector<std::string> PaperRangeNotes(const RunConfig& config);

}  // namespace cher::config
