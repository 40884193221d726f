#pragma once
/// @file
/// A finished run's kept policy, RUN_DIR/policy.ckpt: the acting networks of each level, the
/// worker's critics (what --transfer-worker and the cooperative gradient read), the run's
/// resolved config and identity — no replay, no targets, no optimiser state. A checked file
/// (util/checked_file.h) of the sections "policy-identity", "config", "acting" and, for the
/// hierarchical algorithms, "worker", so that it stands alone: `evaluate`, `cher-inspect video`
/// and `--transfer-worker` need nothing else of the run.

#include <cstdint>
#include <string>

#include "common/messages/messages.h"

namespace cher::rl {

class LearnerCore;

/// What a policy file holds.
struct PolicyFile {
  std::string run_id;
  std::string env;
  std::string algo;
  int64_t steps = 0;          ///< the learner's steps when the policy was kept
  int64_t identity_hash = 0;  ///< config::IdentityHash of the run's config
  std::string config_toml;    ///< the run's resolved config.toml
  WeightsVersion acting;      ///< "worker_actor", and "manager_actor" when hierarchical
  /// The worker's actor, critic 1 and critic 2 as flat parameters (empty for flat TD3).
  std::string worker;
};

/// The file name a run keeps its policy under, in its run directory.
inline constexpr const char* kPolicyFileName = "policy.ckpt";

/// `core`'s policy, of the run `run_id` with `config_toml` and `identity_hash`.
/// @throws cher::Error when a network has non-finite parameters (LearnerCore::PolicyWeights).
PolicyFile MakePolicyFile(const LearnerCore& core, const std::string& run_id,
                          const std::string& env, int64_t identity_hash,
                          const std::string& config_toml);

/// The file's bytes.
std::string EncodePolicyFile(const PolicyFile& policy);

/// Whether `path` begins as a policy file does (a checked file whose first section is
/// "policy-identity"); false for a learner checkpoint or anything else.
bool IsPolicyFile(const std::string& path);

/// Reads and checks a policy file. @throws cher::Error naming `path` when it cannot be read,
/// fails a checksum or is not a policy file.
PolicyFile ReadPolicyFile(const std::string& path);

}  // namespace cher::rl
