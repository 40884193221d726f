#pragma once
/// @file
/// Plain message structs shared by actor, learner and learning core. They hold the fields of the
/// LCM types in lcmtypes/ but know nothing of LCM: message_fields.h describes which field of
/// which type each member is, common/transport encodes and decodes them from that description,
/// and common/rl consumes them without linking LCM. A 2-D LCM array is one flat row-major vector.

#include <cstdint>
#include <string>
#include <vector>

namespace cher {

/// Consecutive environment steps from one actor; every per-step array is row-major with
/// num_steps rows (e.g. obs holds num_steps × obs_dim values).
struct TransitionChunk {
  int64_t utime = 0;
  std::string run_id;
  int32_t actor_id = 0;
  int64_t actor_incarnation = 0;
  int64_t seq = 0;
  std::string env_name;
  int64_t config_hash = 0;
  int64_t learner_incarnation = 0;
  int64_t weights_version = -1;
  int64_t actor_steps = 0;

  int32_t obs_dim = 0;
  int32_t context_dim = 0;
  int32_t goal_dim = 0;
  int32_t action_dim = 0;
  int32_t num_steps = 0;

  std::vector<float> obs;              ///< num_steps × obs_dim
  std::vector<float> next_obs;         ///< num_steps × obs_dim
  std::vector<float> context;          ///< num_steps × context_dim
  std::vector<float> next_context;     ///< num_steps × context_dim
  std::vector<float> goal;             ///< num_steps × goal_dim
  std::vector<float> action;           ///< num_steps × action_dim
  std::vector<float> reward;           ///< num_steps
  std::vector<int32_t> episode_step;   ///< num_steps
  std::vector<int64_t> episode_index;  ///< num_steps
  std::vector<int8_t> period_start;    ///< num_steps
  std::vector<int8_t> subgoal_tested;  ///< num_steps
  std::vector<int8_t> done;            ///< num_steps
  std::vector<int8_t> truncated;       ///< num_steps

  std::vector<std::string> info_names;  ///< num_info names
  std::vector<float> info;              ///< num_steps × num_info

  /// Frames of the tasks whose manager sees an image: bytes per frame, 0 for the others (which
  /// travel as lcmt_transition_chunk; a chunk with frames as lcmt_image_transition_chunk). An
  /// actor draws those the learner reads, a period's first image and its last next image; the
  /// others are zero.
  int32_t image_bytes = 0;
  std::vector<uint8_t> image;       ///< num_steps × image_bytes: the frame of s_t
  std::vector<uint8_t> next_image;  ///< num_steps × image_bytes: the frame of s_{t+1}

  /// Sizes every array for num_steps and the dimensions already set; values are zeroed.
  void Resize(int32_t steps, int32_t num_info);

  bool operator==(const TransitionChunk&) const = default;
};

/// One fragment of a weights version; see lcmt_weights_fragment.lcm.
struct WeightsFragment {
  int64_t utime = 0;
  std::string run_id;
  int64_t learner_incarnation = 0;
  int64_t version = 0;
  int64_t learner_steps = 0;
  int64_t config_hash = 0;
  int32_t fragment_index = 0;
  int32_t fragment_count = 0;
  int64_t total_bytes = 0;
  int64_t payload_checksum = 0;
  std::vector<std::string> net_names;
  std::vector<int64_t> net_params;
  std::vector<uint8_t> payload;

  bool operator==(const WeightsFragment&) const = default;
};

/// A whole weights version: the float32 parameters of each named network, in order.
struct WeightsVersion {
  int64_t learner_incarnation = 0;
  int64_t version = 0;
  int64_t learner_steps = 0;
  int64_t config_hash = 0;
  std::vector<std::string> net_names;
  std::vector<std::vector<float>> net_params;

  bool operator==(const WeightsVersion&) const = default;
};

/// One finished episode; see lcmt_episode_summary.lcm.
struct EpisodeSummary {
  int64_t utime = 0;
  std::string run_id;
  int32_t actor_id = 0;
  int64_t actor_incarnation = 0;
  bool is_eval = false;
  int64_t episode_index = 0;
  int64_t learner_incarnation = 0;
  int64_t weights_version = -1;
  int64_t learner_steps = 0;
  int64_t actor_steps = 0;
  int32_t length = 0;
  double episode_return = 0.0;
  bool success = false;
  bool truncated = false;
  int32_t target_index = -1;
  std::vector<std::string> info_names;
  std::vector<double> info;

  bool operator==(const EpisodeSummary&) const = default;
};

/// Learner metrics; see lcmt_metrics.lcm.
struct Metrics {
  int64_t utime = 0;
  std::string run_id;
  int64_t learner_incarnation = 0;
  int64_t steps = 0;
  int64_t episodes = 0;
  int64_t updates_worker = 0;
  int64_t updates_manager = 0;
  int64_t weights_version = 0;
  double steps_per_s = 0.0;
  double updates_per_s = 0.0;
  int64_t replay_size = 0;
  double lambda = 0.0;
  double q_worker = 0.0;
  std::vector<std::string> names;
  std::vector<double> values;

  bool operator==(const Metrics&) const = default;
};

/// Liveness of one process; see lcmt_heartbeat.lcm.
struct Heartbeat {
  int64_t utime = 0;
  std::string run_id;
  std::string role;
  int32_t actor_id = -1;
  int64_t incarnation = 0;
  int32_t pid = 0;
  std::string hostname;
  std::string state;
  std::string env_name;
  int64_t config_hash = 0;
  int32_t obs_dim = 0;
  int32_t context_dim = 0;
  int32_t goal_dim = 0;
  int32_t action_dim = 0;
  int64_t steps = 0;
  int64_t weights_version = 0;
  double rss_mb = 0.0;

  bool operator==(const Heartbeat&) const = default;
};

/// What CONTROL may command.
enum class ControlCommand : int8_t { kRun = 0, kStop = 1, kPause = 2 };

/// Flow control and lifecycle; see lcmt_control.lcm.
struct Control {
  int64_t utime = 0;
  std::string run_id;
  int64_t learner_incarnation = 0;
  ControlCommand command = ControlCommand::kRun;
  std::string reason;
  int64_t learner_steps = 0;
  int64_t step_limit = 0;
  std::vector<int32_t> actor_ids;
  std::vector<int64_t> actor_incarnations;
  std::vector<int64_t> actor_ingested_steps;
  std::vector<int64_t> credit_steps;

  bool operator==(const Control&) const = default;
};

/// Which chunks the learner ingested before an update step; see lcmt_ingest_record.lcm.
struct IngestRecord {
  int64_t utime = 0;
  std::string run_id;
  int64_t learner_incarnation = 0;
  int64_t record_index = 0;
  int64_t learner_steps = 0;
  int64_t updates_before = 0;
  int64_t updates_after = 0;
  std::vector<int32_t> actor_ids;
  std::vector<int64_t> actor_incarnations;
  std::vector<int64_t> seqs;

  bool operator==(const IngestRecord&) const = default;
};

/// The resolved run configuration; see lcmt_config.lcm.
struct ConfigMessage {
  int64_t utime = 0;
  std::string run_id;
  int64_t learner_incarnation = 0;
  int64_t config_hash = 0;
  std::string lcm_url;
  std::string config_toml;

  bool operator==(const ConfigMessage&) const = default;
};

}  // namespace cher
