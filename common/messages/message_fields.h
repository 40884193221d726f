#pragma once
/// @file
/// Every CHER message described once (fields.h): the fields of each lcmtypes/*.lcm file in its
/// order, the member of messages.h each fills, and the checks a received value must pass.
/// Relations between fields (an index below its count, sums) are checked by the transport.

#include <string_view>
#include <tuple>
#include <type_traits>

#include "common/messages/fields.h"
#include "common/messages/messages.h"

namespace cher::fields {

/// lcmt_transition_chunk, version 1 of the chunk (no frames).
struct TransitionChunkFields {
  using Plain = TransitionChunk;
  static constexpr std::string_view kLcmName = "lcmt_transition_chunk";
  static constexpr std::string_view kLabel = "chunk";
  using C = TransitionChunk;
  static constexpr std::tuple kFields{
      Value("utime", &C::utime),
      RunId(&C::run_id),
      Value("actor_id", &C::actor_id).Range(0, Limit::kActors, -1),
      Value("actor_incarnation", &C::actor_incarnation),
      Value("seq", &C::seq).AtLeast(0),
      Text("env_name", &C::env_name, Limit::kName).NonEmpty(),
      Value("config_hash", &C::config_hash),
      Value("learner_incarnation", &C::learner_incarnation),
      Value("weights_version", &C::weights_version).AtLeast(-1),
      Value("actor_steps", &C::actor_steps).AtLeast(0),
      Dimension("obs_dim", &C::obs_dim, Limit::kDim),
      Dimension("context_dim", &C::context_dim, Limit::kDim),
      Dimension("goal_dim", &C::goal_dim, Limit::kDim),
      Dimension("action_dim", &C::action_dim, Limit::kDim),
      Count("num_steps", &C::num_steps, Limit::kChunkSteps).Range(1, Limit::kChunkSteps),
      Array("obs", &C::obs, "num_steps", "obs_dim").Finite(),
      Array("next_obs", &C::next_obs, "num_steps", "obs_dim").Finite(),
      Array("context", &C::context, "num_steps", "context_dim").Finite(),
      Array("next_context", &C::next_context, "num_steps", "context_dim").Finite(),
      Array("goal", &C::goal, "num_steps", "goal_dim").Finite(),
      Array("action", &C::action, "num_steps", "action_dim").Finite(),
      Array("reward", &C::reward, "num_steps").Finite(),
      Array("episode_step", &C::episode_step, "num_steps").AtLeast(0),
      Array("episode_index", &C::episode_index, "num_steps").AtLeast(0),
      Array("period_start", &C::period_start, "num_steps").Flags(),
      Array("subgoal_tested", &C::subgoal_tested, "num_steps").Flags(),
      Array("done", &C::done, "num_steps").Flags(),
      Array("truncated", &C::truncated, "num_steps").Flags(),
      LengthOf("num_info", &C::info_names, Limit::kNamedValues, "info name"),
      Strings("info_names", &C::info_names, "num_info", Limit::kName),
      Array("info", &C::info, "num_steps", "num_info").Finite(),
  };
};

/// lcmt_image_transition_chunk, version 2 of the chunk: version 1's fields, then the frames.
struct ImageTransitionChunkFields {
  using Plain = TransitionChunk;
  static constexpr std::string_view kLcmName = "lcmt_image_transition_chunk";
  static constexpr std::string_view kLabel = "chunk";
  using C = TransitionChunk;
  static constexpr std::tuple kFields{
      Nested<TransitionChunkFields>{"steps"},
      Count("num_steps", &C::num_steps, Limit::kChunkSteps),
      Dimension("image_bytes", &C::image_bytes, Limit::kImageBytes),
      Array("image", &C::image, "num_steps", "image_bytes"),
      Array("next_image", &C::next_image, "num_steps", "image_bytes"),
  };
};

/// lcmt_weights_fragment.
struct WeightsFragmentFields {
  using Plain = WeightsFragment;
  static constexpr std::string_view kLcmName = "lcmt_weights_fragment";
  static constexpr std::string_view kLabel = "weights fragment";
  using C = WeightsFragment;
  static constexpr std::tuple kFields{
      Value("utime", &C::utime),
      RunId(&C::run_id),
      Value("learner_incarnation", &C::learner_incarnation),
      Value("version", &C::version).AtLeast(1),
      Value("learner_steps", &C::learner_steps).AtLeast(0),
      Value("config_hash", &C::config_hash),
      Value("fragment_index", &C::fragment_index),
      Value("fragment_count", &C::fragment_count).Range(1, Limit::kFragments),
      Value("total_bytes", &C::total_bytes),
      Value("payload_checksum", &C::payload_checksum),
      LengthOf("num_nets", &C::net_names, Limit::kNets, "net name"),
      Strings("net_names", &C::net_names, "num_nets", Limit::kName),
      Array("net_params", &C::net_params, "num_nets").AtLeast(0),
      LengthOf("payload_size", &C::payload, Limit::kFragmentPayload, "payload byte"),
      Array("payload", &C::payload, "payload_size"),
  };
};

/// lcmt_episode_summary.
struct EpisodeSummaryFields {
  using Plain = EpisodeSummary;
  static constexpr std::string_view kLcmName = "lcmt_episode_summary";
  static constexpr std::string_view kLabel = "episode summary";
  using C = EpisodeSummary;
  static constexpr std::tuple kFields{
      Value("utime", &C::utime),
      RunId(&C::run_id),
      Value("actor_id", &C::actor_id).Range(-1, Limit::kActors, -1),
      Value("actor_incarnation", &C::actor_incarnation),
      Value("is_eval", &C::is_eval),
      Value("episode_index", &C::episode_index).AtLeast(0),
      Value("learner_incarnation", &C::learner_incarnation),
      Value("weights_version", &C::weights_version).AtLeast(-1),
      Value("learner_steps", &C::learner_steps).AtLeast(0),
      Value("actor_steps", &C::actor_steps).AtLeast(0),
      Value("length", &C::length).AtLeast(0),
      Value("episode_return", &C::episode_return).Finite(),
      Value("success", &C::success),
      Value("truncated", &C::truncated),
      Value("target_index", &C::target_index).AtLeast(-1),
      LengthOf("num_info", &C::info_names, Limit::kNamedValues, "info name"),
      Strings("info_names", &C::info_names, "num_info", Limit::kName),
      Array("info", &C::info, "num_info").Finite(),
  };
};

/// lcmt_metrics.
struct MetricsFields {
  using Plain = Metrics;
  static constexpr std::string_view kLcmName = "lcmt_metrics";
  static constexpr std::string_view kLabel = "metrics";
  using C = Metrics;
  static constexpr std::tuple kFields{
      Value("utime", &C::utime),
      RunId(&C::run_id),
      Value("learner_incarnation", &C::learner_incarnation),
      Value("steps", &C::steps).AtLeast(0),
      Value("episodes", &C::episodes).AtLeast(0),
      Value("updates_worker", &C::updates_worker).AtLeast(0),
      Value("updates_manager", &C::updates_manager).AtLeast(0),
      Value("weights_version", &C::weights_version).AtLeast(0),
      Value("steps_per_s", &C::steps_per_s).Finite(),
      Value("updates_per_s", &C::updates_per_s).Finite(),
      Value("replay_size", &C::replay_size).AtLeast(0),
      Value("lambda", &C::lambda).Finite(),
      Value("q_worker", &C::q_worker).Finite(),
      LengthOf("num_values", &C::names, Limit::kNamedValues, "name"),
      Strings("names", &C::names, "num_values", Limit::kName),
      Array("values", &C::values, "num_values").Finite(),
  };
};

/// The roles and states a heartbeat may name.
inline constexpr std::string_view kHeartbeatRoles[] = {"learner", "actor", "eval", "coordinator"};
inline constexpr std::string_view kHeartbeatStates[] = {"starting", "running", "waiting",
                                                        "stopping"};

/// lcmt_heartbeat. Its dimensions are values, not dimensions: a receiver compares them itself,
/// to name a mismatched process rather than drop its heartbeat.
struct HeartbeatFields {
  using Plain = Heartbeat;
  static constexpr std::string_view kLcmName = "lcmt_heartbeat";
  static constexpr std::string_view kLabel = "heartbeat";
  using C = Heartbeat;
  static constexpr std::tuple kFields{
      Value("utime", &C::utime),
      RunId(&C::run_id),
      Text("role", &C::role, Limit::kName).OneOf(kHeartbeatRoles),
      Value("actor_id", &C::actor_id).Range(-1, Limit::kActors, -1),
      Value("incarnation", &C::incarnation),
      Value("pid", &C::pid).AtLeast(0),
      Text("hostname", &C::hostname, Limit::kName),
      Text("state", &C::state, Limit::kName).OneOf(kHeartbeatStates),
      Text("env_name", &C::env_name, Limit::kName),
      Value("config_hash", &C::config_hash),
      Value("obs_dim", &C::obs_dim).Range(0, Limit::kDim),
      Value("context_dim", &C::context_dim).Range(0, Limit::kDim),
      Value("goal_dim", &C::goal_dim).Range(0, Limit::kDim),
      Value("action_dim", &C::action_dim).Range(0, Limit::kDim),
      Value("steps", &C::steps).AtLeast(0),
      Value("weights_version", &C::weights_version).AtLeast(-1),
      Value("rss_mb", &C::rss_mb).Finite(),
  };
};

/// lcmt_control.
struct ControlFields {
  using Plain = Control;
  static constexpr std::string_view kLcmName = "lcmt_control";
  static constexpr std::string_view kLabel = "control";
  using C = Control;
  static constexpr std::tuple kFields{
      Value("utime", &C::utime),
      RunId(&C::run_id),
      Value("learner_incarnation", &C::learner_incarnation),
      Value("command", &C::command).Range(0, 2),
      Text("reason", &C::reason, Limit::kText),
      Value("learner_steps", &C::learner_steps).AtLeast(0),
      Value("step_limit", &C::step_limit).AtLeast(0),
      LengthOf("num_actors", &C::actor_ids, Limit::kActors, "actor id"),
      Array("actor_ids", &C::actor_ids, "num_actors").AtLeast(0),
      Array("actor_incarnations", &C::actor_incarnations, "num_actors"),
      Array("actor_ingested_steps", &C::actor_ingested_steps, "num_actors").AtLeast(0),
      // -1: the learner rejects that actor (config mismatch)
      Array("credit_steps", &C::credit_steps, "num_actors").AtLeast(-1),
  };
};

/// lcmt_ingest_record.
struct IngestRecordFields {
  using Plain = IngestRecord;
  static constexpr std::string_view kLcmName = "lcmt_ingest_record";
  static constexpr std::string_view kLabel = "ingest record";
  using C = IngestRecord;
  static constexpr auto kFields =
      std::make_tuple(Value("utime", &C::utime), RunId(&C::run_id),
                      Value("learner_incarnation", &C::learner_incarnation),
                      Value("record_index", &C::record_index).AtLeast(0),
                      Value("learner_steps", &C::learner_steps).AtLeast(0),
                      Value("updates_before", &C::updates_before).AtLeast(0),
                      Value("updates_after", &C::updates_after),
                      LengthOf("num_chunks", &C::actor_ids, Limit::kIngestChunks, "actor id"),
                      Array("actor_ids", &C::actor_ids, "num_chunks").AtLeast(0),
                      Array("actor_incarnations", &C::actor_incarnations, "num_chunks"),
                      Array("seqs", &C::seqs, "num_chunks").AtLeast(0));
};

/// lcmt_config.
struct ConfigMessageFields {
  using Plain = ConfigMessage;
  static constexpr std::string_view kLcmName = "lcmt_config";
  static constexpr std::string_view kLabel = "config";
  using C = ConfigMessage;
  static constexpr std::tuple kFields{
      Value("utime", &C::utime),
      RunId(&C::run_id),
      Value("learner_incarnation", &C::learner_incarnation),
      Value("config_hash", &C::config_hash),
      Text("lcm_url", &C::lcm_url, Limit::kName),
      Text("config_toml", &C::config_toml, Limit::kText),
  };
};

/// Every description, version 1 of the chunk before version 2.
using AllFields =
    std::tuple<TransitionChunkFields, ImageTransitionChunkFields, WeightsFragmentFields,
               EpisodeSummaryFields, MetricsFields, HeartbeatFields, ControlFields,
               IngestRecordFields, ConfigMessageFields>;

namespace internal {

template <typename Plain, typename Tuple>
struct FirstFor;
template <typename Plain, typename Head, typename... Tail>
struct FirstFor<Plain, std::tuple<Head, Tail...>> {
  using type = std::conditional_t<std::is_same_v<typename Head::Plain, Plain>, Head,
                                  typename FirstFor<Plain, std::tuple<Tail...>>::type>;
};
template <typename Plain, typename Last>
struct FirstFor<Plain, std::tuple<Last>> {
  using type = Last;
};

}  // namespace internal

/// The description a plain struct is sent as: the first for it in AllFields (for a chunk,
/// version 1; version 2 carries frames).
template <typename Plain>
using FieldsOf = typename internal::FirstFor<Plain, AllFields>::type;

}  // namespace cher::fields
