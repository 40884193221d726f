#include "common/transport/codec.h"

#include <exception>
#include <limits>
#include <string>

#include "common/util/check.h"

namespace cher::transport {
namespace {

/// Splits a row-major array of `rows` × `cols` values into the nested rows LCM wants.
template <typename T>
std::vector<std::vector<T>> ToRows(const std::vector<T>& flat, int32_t rows, int32_t cols,
                                   const char* field) {
  const size_t expected = static_cast<size_t>(rows) * static_cast<size_t>(cols);
  CHER_THROW_UNLESS(flat.size() == expected, "chunk ", field, " holds ", flat.size(),
                    " values, expected ", rows, " x ", cols, " = ", expected);
  std::vector<std::vector<T>> out(static_cast<size_t>(rows));
  for (size_t r = 0; r < out.size(); ++r) {
    const auto begin = flat.begin() + static_cast<std::ptrdiff_t>(r * static_cast<size_t>(cols));
    out[r].assign(begin, begin + cols);
  }
  return out;
}

/// Joins nested rows of `cols` values each back into one row-major array.
template <typename T>
std::vector<T> FromRows(const std::vector<std::vector<T>>& rows, int32_t num_rows, int32_t cols,
                        const char* field) {
  CHER_THROW_UNLESS(rows.size() == static_cast<size_t>(num_rows), "chunk ", field, " has ",
                    rows.size(), " rows, expected ", num_rows);
  std::vector<T> flat;
  flat.reserve(static_cast<size_t>(num_rows) * static_cast<size_t>(cols));
  for (const auto& row : rows) {
    // the generated decoder leaves rows of a zero-width array empty
    if (cols == 0) continue;
    CHER_THROW_UNLESS(row.size() == static_cast<size_t>(cols), "chunk ", field, " row has ",
                      row.size(), " values, expected ", cols);
    flat.insert(flat.end(), row.begin(), row.end());
  }
  return flat;
}

template <typename T>
void DemandSize(const std::vector<T>& values, size_t expected, const char* type, const char* field,
                const char* why) {
  CHER_THROW_UNLESS(values.size() == expected, type, " ", field, " holds ", values.size(),
                    " values, expected ", expected, " (", why, ")");
}

int32_t CountOf(size_t n, const char* type, const char* field) {
  CHER_THROW_UNLESS(n <= static_cast<size_t>(std::numeric_limits<int32_t>::max()), type, " ", field,
                    " holds ", n, " values, more than an int32 count");
  return static_cast<int32_t>(n);
}

/// Strings are encoded by strlen: one holding a NUL would silently lose its tail.
void DemandNoNul(const std::string& text, const char* type, const char* field) {
  CHER_THROW_UNLESS(text.find('\0') == std::string::npos, type, " ", field,
                    " holds a NUL at character ", text.find('\0'), "; LCM strings cannot");
}

/// Rejects int8 flags that do not map back to a bool, before they are lost in FromLcm.
std::optional<DecodeError> CheckFlag(int8_t value, const char* field) {
  if (value == 0 || value == 1) return std::nullopt;
  return DecodeError{RejectReason::kRange, std::string("episode summary ") + field + " is " +
                                               std::to_string(value) + ", expected 0 or 1"};
}

template <typename Lcm>
std::optional<DecodeError> CheckLcmOnly(const Lcm&) {
  return std::nullopt;
}

std::optional<DecodeError> CheckLcmOnly(const cher::lcmt_episode_summary& m) {
  if (auto e = CheckFlag(m.is_eval, "is_eval")) return e;
  if (auto e = CheckFlag(m.success, "success")) return e;
  return CheckFlag(m.truncated, "truncated");
}

}  // namespace

cher::lcmt_transition_chunk ToLcm(const TransitionChunk& m) {
  CHER_THROW_UNLESS(m.num_steps >= 0 && m.obs_dim >= 0 && m.context_dim >= 0 && m.goal_dim >= 0 &&
                        m.action_dim >= 0,
                    "chunk sizes must be >= 0, got num_steps ", m.num_steps, ", obs_dim ",
                    m.obs_dim, ", context_dim ", m.context_dim, ", goal_dim ", m.goal_dim,
                    ", action_dim ", m.action_dim);
  DemandNoNul(m.run_id, "chunk", "run_id");
  DemandNoNul(m.env_name, "chunk", "env_name");
  for (const auto& name : m.info_names) DemandNoNul(name, "chunk", "info_names");
  const auto n = static_cast<size_t>(m.num_steps);
  const int32_t num_info = CountOf(m.info_names.size(), "chunk", "info_names");
  cher::lcmt_transition_chunk out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.actor_id = m.actor_id;
  out.actor_incarnation = m.actor_incarnation;
  out.seq = m.seq;
  out.env_name = m.env_name;
  out.config_hash = m.config_hash;
  out.learner_incarnation = m.learner_incarnation;
  out.weights_version = m.weights_version;
  out.actor_steps = m.actor_steps;
  out.obs_dim = m.obs_dim;
  out.context_dim = m.context_dim;
  out.goal_dim = m.goal_dim;
  out.action_dim = m.action_dim;
  out.num_steps = m.num_steps;
  out.obs = ToRows(m.obs, m.num_steps, m.obs_dim, "obs");
  out.next_obs = ToRows(m.next_obs, m.num_steps, m.obs_dim, "next_obs");
  out.context = ToRows(m.context, m.num_steps, m.context_dim, "context");
  out.next_context = ToRows(m.next_context, m.num_steps, m.context_dim, "next_context");
  out.goal = ToRows(m.goal, m.num_steps, m.goal_dim, "goal");
  out.action = ToRows(m.action, m.num_steps, m.action_dim, "action");
  DemandSize(m.reward, n, "chunk", "reward", "num_steps");
  DemandSize(m.episode_step, n, "chunk", "episode_step", "num_steps");
  DemandSize(m.episode_index, n, "chunk", "episode_index", "num_steps");
  DemandSize(m.period_start, n, "chunk", "period_start", "num_steps");
  DemandSize(m.subgoal_tested, n, "chunk", "subgoal_tested", "num_steps");
  DemandSize(m.done, n, "chunk", "done", "num_steps");
  DemandSize(m.truncated, n, "chunk", "truncated", "num_steps");
  out.reward = m.reward;
  out.episode_step = m.episode_step;
  out.episode_index = m.episode_index;
  out.period_start = m.period_start;
  out.subgoal_tested = m.subgoal_tested;
  out.done = m.done;
  out.truncated = m.truncated;
  out.num_info = num_info;
  out.info_names = m.info_names;
  out.info = ToRows(m.info, m.num_steps, num_info, "info");
  return out;
}

TransitionChunk FromLcm(const cher::lcmt_transition_chunk& m) {
  TransitionChunk out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.actor_id = m.actor_id;
  out.actor_incarnation = m.actor_incarnation;
  out.seq = m.seq;
  out.env_name = m.env_name;
  out.config_hash = m.config_hash;
  out.learner_incarnation = m.learner_incarnation;
  out.weights_version = m.weights_version;
  out.actor_steps = m.actor_steps;
  out.obs_dim = m.obs_dim;
  out.context_dim = m.context_dim;
  out.goal_dim = m.goal_dim;
  out.action_dim = m.action_dim;
  out.num_steps = m.num_steps;
  out.obs = FromRows(m.obs, m.num_steps, m.obs_dim, "obs");
  out.next_obs = FromRows(m.next_obs, m.num_steps, m.obs_dim, "next_obs");
  out.context = FromRows(m.context, m.num_steps, m.context_dim, "context");
  out.next_context = FromRows(m.next_context, m.num_steps, m.context_dim, "next_context");
  out.goal = FromRows(m.goal, m.num_steps, m.goal_dim, "goal");
  out.action = FromRows(m.action, m.num_steps, m.action_dim, "action");
  out.reward = m.reward;
  out.episode_step = m.episode_step;
  out.episode_index = m.episode_index;
  out.period_start = m.period_start;
  out.subgoal_tested = m.subgoal_tested;
  out.done = m.done;
  out.truncated = m.truncated;
  out.info_names = m.info_names;
  out.info = FromRows(m.info, m.num_steps, m.num_info, "info");
  return out;
}

cher::lcmt_image_transition_chunk ToImageLcm(const TransitionChunk& m) {
  CHER_THROW_UNLESS(m.image_bytes > 0, "chunk image_bytes is ", m.image_bytes,
                    ", expected > 0 for the chunk version with frames");
  cher::lcmt_image_transition_chunk out;
  out.steps = ToLcm(m);
  out.num_steps = m.num_steps;
  out.image_bytes = m.image_bytes;
  out.image = ToRows(m.image, m.num_steps, m.image_bytes, "image");
  out.next_image = ToRows(m.next_image, m.num_steps, m.image_bytes, "next_image");
  return out;
}

TransitionChunk FromLcm(const cher::lcmt_image_transition_chunk& m) {
  CHER_THROW_UNLESS(m.num_steps == m.steps.num_steps, "image chunk num_steps ", m.num_steps,
                    " differs from its nested chunk's ", m.steps.num_steps);
  TransitionChunk out = FromLcm(m.steps);
  out.image_bytes = m.image_bytes;
  out.image = FromRows(m.image, m.num_steps, m.image_bytes, "image");
  out.next_image = FromRows(m.next_image, m.num_steps, m.image_bytes, "next_image");
  return out;
}

cher::lcmt_weights_fragment ToLcm(const WeightsFragment& m) {
  DemandSize(m.net_params, m.net_names.size(), "weights fragment", "net_params",
             "one per net name");
  CHER_THROW_UNLESS(m.payload.size() <= static_cast<size_t>(kMaxFragmentPayload),
                    "weights fragment payload is ", m.payload.size(),
                    " bytes, expected <= ", kMaxFragmentPayload);
  DemandNoNul(m.run_id, "weights fragment", "run_id");
  for (const auto& name : m.net_names) DemandNoNul(name, "weights fragment", "net_names");
  cher::lcmt_weights_fragment out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.learner_incarnation = m.learner_incarnation;
  out.version = m.version;
  out.learner_steps = m.learner_steps;
  out.config_hash = m.config_hash;
  out.fragment_index = m.fragment_index;
  out.fragment_count = m.fragment_count;
  out.total_bytes = m.total_bytes;
  out.payload_checksum = m.payload_checksum;
  out.num_nets = CountOf(m.net_names.size(), "weights fragment", "net_names");
  out.net_names = m.net_names;
  out.net_params = m.net_params;
  out.payload_size = static_cast<int32_t>(m.payload.size());
  out.payload = m.payload;
  return out;
}

WeightsFragment FromLcm(const cher::lcmt_weights_fragment& m) {
  WeightsFragment out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.learner_incarnation = m.learner_incarnation;
  out.version = m.version;
  out.learner_steps = m.learner_steps;
  out.config_hash = m.config_hash;
  out.fragment_index = m.fragment_index;
  out.fragment_count = m.fragment_count;
  out.total_bytes = m.total_bytes;
  out.payload_checksum = m.payload_checksum;
  out.net_names = m.net_names;
  out.net_params = m.net_params;
  out.payload = m.payload;
  return out;
}

cher::lcmt_episode_summary ToLcm(const EpisodeSummary& m) {
  DemandSize(m.info, m.info_names.size(), "episode summary", "info", "one per info name");
  DemandNoNul(m.run_id, "episode summary", "run_id");
  for (const auto& name : m.info_names) DemandNoNul(name, "episode summary", "info_names");
  cher::lcmt_episode_summary out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.actor_id = m.actor_id;
  out.actor_incarnation = m.actor_incarnation;
  out.is_eval = m.is_eval ? 1 : 0;
  out.episode_index = m.episode_index;
  out.learner_incarnation = m.learner_incarnation;
  out.weights_version = m.weights_version;
  out.learner_steps = m.learner_steps;
  out.actor_steps = m.actor_steps;
  out.length = m.length;
  out.episode_return = m.episode_return;
  out.success = m.success ? 1 : 0;
  out.truncated = m.truncated ? 1 : 0;
  out.target_index = m.target_index;
  out.num_info = CountOf(m.info_names.size(), "episode summary", "info_names");
  out.info_names = m.info_names;
  out.info = m.info;
  return out;
}

EpisodeSummary FromLcm(const cher::lcmt_episode_summary& m) {
  EpisodeSummary out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.actor_id = m.actor_id;
  out.actor_incarnation = m.actor_incarnation;
  out.is_eval = m.is_eval != 0;
  out.episode_index = m.episode_index;
  out.learner_incarnation = m.learner_incarnation;
  out.weights_version = m.weights_version;
  out.learner_steps = m.learner_steps;
  out.actor_steps = m.actor_steps;
  out.length = m.length;
  out.episode_return = m.episode_return;
  out.success = m.success != 0;
  out.truncated = m.truncated != 0;
  out.target_index = m.target_index;
  out.info_names = m.info_names;
  out.info = m.info;
  return out;
}

cher::lcmt_metrics ToLcm(const Metrics& m) {
  DemandSize(m.values, m.names.size(), "metrics", "values", "one per name");
  DemandNoNul(m.run_id, "metrics", "run_id");
  for (const auto& name : m.names) DemandNoNul(name, "metrics", "names");
  cher::lcmt_metrics out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.learner_incarnation = m.learner_incarnation;
  out.steps = m.steps;
  out.episodes = m.episodes;
  out.updates_worker = m.updates_worker;
  out.updates_manager = m.updates_manager;
  out.weights_version = m.weights_version;
  out.steps_per_s = m.steps_per_s;
  out.updates_per_s = m.updates_per_s;
  out.replay_size = m.replay_size;
  out.lambda = m.lambda;
  out.q_worker = m.q_worker;
  out.num_values = CountOf(m.names.size(), "metrics", "names");
  out.names = m.names;
  out.values = m.values;
  return out;
}

Metrics FromLcm(const cher::lcmt_metrics& m) {
  Metrics out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.learner_incarnation = m.learner_incarnation;
  out.steps = m.steps;
  out.episodes = m.episodes;
  out.updates_worker = m.updates_worker;
  out.updates_manager = m.updates_manager;
  out.weights_version = m.weights_version;
  out.steps_per_s = m.steps_per_s;
  out.updates_per_s = m.updates_per_s;
  out.replay_size = m.replay_size;
  out.lambda = m.lambda;
  out.q_worker = m.q_worker;
  out.names = m.names;
  out.values = m.values;
  return out;
}

cher::lcmt_heartbeat ToLcm(const Heartbeat& m) {
  for (const std::string* text : {&m.run_id, &m.role, &m.hostname, &m.state, &m.env_name}) {
    DemandNoNul(*text, "heartbeat", "a string field");
  }
  cher::lcmt_heartbeat out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.role = m.role;
  out.actor_id = m.actor_id;
  out.incarnation = m.incarnation;
  out.pid = m.pid;
  out.hostname = m.hostname;
  out.state = m.state;
  out.env_name = m.env_name;
  out.config_hash = m.config_hash;
  out.obs_dim = m.obs_dim;
  out.context_dim = m.context_dim;
  out.goal_dim = m.goal_dim;
  out.action_dim = m.action_dim;
  out.steps = m.steps;
  out.weights_version = m.weights_version;
  out.rss_mb = m.rss_mb;
  return out;
}

Heartbeat FromLcm(const cher::lcmt_heartbeat& m) {
  Heartbeat out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.role = m.role;
  out.actor_id = m.actor_id;
  out.incarnation = m.incarnation;
  out.pid = m.pid;
  out.hostname = m.hostname;
  out.state = m.state;
  out.env_name = m.env_name;
  out.config_hash = m.config_hash;
  out.obs_dim = m.obs_dim;
  out.context_dim = m.context_dim;
  out.goal_dim = m.goal_dim;
  out.action_dim = m.action_dim;
  out.steps = m.steps;
  out.weights_version = m.weights_version;
  out.rss_mb = m.rss_mb;
  return out;
}

cher::lcmt_control ToLcm(const Control& m) {
  const size_t n = m.actor_ids.size();
  DemandSize(m.actor_incarnations, n, "control", "actor_incarnations", "one per actor id");
  DemandSize(m.actor_ingested_steps, n, "control", "actor_ingested_steps", "one per actor id");
  DemandSize(m.credit_steps, n, "control", "credit_steps", "one per actor id");
  DemandNoNul(m.run_id, "control", "run_id");
  DemandNoNul(m.reason, "control", "reason");
  cher::lcmt_control out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.learner_incarnation = m.learner_incarnation;
  out.command = static_cast<int8_t>(m.command);
  out.reason = m.reason;
  out.learner_steps = m.learner_steps;
  out.step_limit = m.step_limit;
  out.num_actors = CountOf(n, "control", "actor_ids");
  out.actor_ids = m.actor_ids;
  out.actor_incarnations = m.actor_incarnations;
  out.actor_ingested_steps = m.actor_ingested_steps;
  out.credit_steps = m.credit_steps;
  return out;
}

Control FromLcm(const cher::lcmt_control& m) {
  Control out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.learner_incarnation = m.learner_incarnation;
  // any int8 is a valid value of the enum's underlying type; CheckMessage rejects unknown ones
  out.command = static_cast<ControlCommand>(m.command);
  out.reason = m.reason;
  out.learner_steps = m.learner_steps;
  out.step_limit = m.step_limit;
  out.actor_ids = m.actor_ids;
  out.actor_incarnations = m.actor_incarnations;
  out.actor_ingested_steps = m.actor_ingested_steps;
  out.credit_steps = m.credit_steps;
  return out;
}

cher::lcmt_ingest_record ToLcm(const IngestRecord& m) {
  const size_t n = m.actor_ids.size();
  DemandSize(m.actor_incarnations, n, "ingest record", "actor_incarnations", "one per actor id");
  DemandSize(m.seqs, n, "ingest record", "seqs", "one per actor id");
  DemandNoNul(m.run_id, "ingest record", "run_id");
  cher::lcmt_ingest_record out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.learner_incarnation = m.learner_incarnation;
  out.record_index = m.record_index;
  out.learner_steps = m.learner_steps;
  out.updates_before = m.updates_before;
  out.updates_after = m.updates_after;
  out.num_chunks = CountOf(n, "ingest record", "actor_ids");
  out.actor_ids = m.actor_ids;
  out.actor_incarnations = m.actor_incarnations;
  out.seqs = m.seqs;
  return out;
}

IngestRecord FromLcm(const cher::lcmt_ingest_record& m) {
  IngestRecord out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.learner_incarnation = m.learner_incarnation;
  out.record_index = m.record_index;
  out.learner_steps = m.learner_steps;
  out.updates_before = m.updates_before;
  out.updates_after = m.updates_after;
  out.actor_ids = m.actor_ids;
  out.actor_incarnations = m.actor_incarnations;
  out.seqs = m.seqs;
  return out;
}

cher::lcmt_config ToLcm(const ConfigMessage& m) {
  DemandNoNul(m.run_id, "config", "run_id");
  DemandNoNul(m.lcm_url, "config", "lcm_url");
  DemandNoNul(m.config_toml, "config", "config_toml");
  cher::lcmt_config out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.learner_incarnation = m.learner_incarnation;
  out.config_hash = m.config_hash;
  out.lcm_url = m.lcm_url;
  out.config_toml = m.config_toml;
  return out;
}

ConfigMessage FromLcm(const cher::lcmt_config& m) {
  ConfigMessage out;
  out.utime = m.utime;
  out.run_id = m.run_id;
  out.learner_incarnation = m.learner_incarnation;
  out.config_hash = m.config_hash;
  out.lcm_url = m.lcm_url;
  out.config_toml = m.config_toml;
  return out;
}

namespace {

template <typename Lcm>
std::vector<uint8_t> EncodeLcm(const Lcm& lcm) {
  const int size = lcm.getEncodedSize();
  CHER_THROW_UNLESS(size > 0, Lcm::getTypeName(), " encodes to ", size,
                    " bytes, expected a positive size under 2 GiB");
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  const int written = lcm.encode(bytes.data(), 0, size);
  CHER_THROW_UNLESS(written == size, Lcm::getTypeName(), " encoded ", written, " bytes, expected ",
                    size);
  return bytes;
}

template <typename Lcm, typename Plain>
Decoded<Plain> DecodeAs(std::span<const uint8_t> bytes, const Expectations& expect) {
  // the raw walk proves every length fits the buffer before the generated decoder trusts it
  if (auto error = ValidateWire<Plain>(bytes, expect)) return std::move(*error);
  try {
    Lcm lcm;
    const int size = static_cast<int>(bytes.size());
    const int used = lcm.decode(bytes.data(), 0, size);
    if (used != size) {
      return DecodeError{RejectReason::kLength, std::string(Lcm::getTypeName()) + " decoder used " +
                                                    std::to_string(used) + " of " +
                                                    std::to_string(size) + " validated bytes"};
    }
    if (auto error = CheckLcmOnly(lcm)) return std::move(*error);
    Plain plain = FromLcm(lcm);
    if (auto error = CheckMessage(plain, expect)) return std::move(*error);
    return plain;
  } catch (const std::exception& e) {
    // unreachable after validation; kept so that no input can ever throw out of Decode
    return DecodeError{RejectReason::kLength, std::string(Lcm::getTypeName()) +
                                                  " failed to decode validated bytes: " + e.what()};
  }
}

}  // namespace

template <typename Plain>
std::vector<uint8_t> Encode(const Plain& msg) {
  return EncodeLcm(ToLcm(msg));
}

template <>
std::vector<uint8_t> Encode(const TransitionChunk& msg) {
  // a chunk without frames keeps version 1, so every other task's traffic is unchanged
  if (msg.image_bytes > 0) return EncodeLcm(ToImageLcm(msg));
  CHER_THROW_UNLESS(msg.image.empty() && msg.next_image.empty(), "chunk holds ", msg.image.size(),
                    " frame bytes but image_bytes is ", msg.image_bytes);
  return EncodeLcm(ToLcm(msg));
}

template <typename Plain>
Decoded<Plain> Decode(std::span<const uint8_t> bytes, const Expectations& expect) {
  return DecodeAs<LcmType<Plain>, Plain>(bytes, expect);
}

template <>
Decoded<TransitionChunk> Decode(std::span<const uint8_t> bytes, const Expectations& expect) {
  if (IsImageChunk(bytes)) {
    return DecodeAs<cher::lcmt_image_transition_chunk, TransitionChunk>(bytes, expect);
  }
  return DecodeAs<cher::lcmt_transition_chunk, TransitionChunk>(bytes, expect);
}

#define CHER_INSTANTIATE_CODEC(Plain)                        \
  template std::vector<uint8_t> Encode<Plain>(const Plain&); \
  template Decoded<Plain> Decode<Plain>(std::span<const uint8_t>, const Expectations&);
CHER_INSTANTIATE_CODEC(WeightsFragment)
CHER_INSTANTIATE_CODEC(EpisodeSummary)
CHER_INSTANTIATE_CODEC(Metrics)
CHER_INSTANTIATE_CODEC(Heartbeat)
CHER_INSTANTIATE_CODEC(Control)
CHER_INSTANTIATE_CODEC(IngestRecord)
CHER_INSTANTIATE_CODEC(ConfigMessage)
#undef CHER_INSTANTIATE_CODEC

}  // namespace cher::transport
