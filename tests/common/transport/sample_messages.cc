#include "tests/common/transport/sample_messages.h"

#include <algorithm>

namespace cher::transport::testing {
namespace {

int Int(Rng& rng, int lo, int hi) { return lo + static_cast<int>(rng.Below(hi - lo + 1)); }

int64_t Any64(Rng& rng) { return static_cast<int64_t>(rng.NextU64()); }

int64_t NonNegative(Rng& rng) { return static_cast<int64_t>(rng.NextU64() >> 2); }

std::string Word(Rng& rng, int max_len = 12) {
  std::string s(static_cast<size_t>(Int(rng, 1, max_len)), 'a');
  for (char& c : s) c = static_cast<char>('a' + rng.Below(26));
  return s;
}

std::vector<float> Floats(Rng& rng, size_t n) {
  std::vector<float> v(n);
  for (float& x : v) x = static_cast<float>(rng.Normal(0.0, 3.0));
  return v;
}

std::vector<int8_t> Flags(Rng& rng, size_t n) {
  std::vector<int8_t> v(n);
  for (int8_t& x : v) x = static_cast<int8_t>(rng.Below(2));
  return v;
}

std::vector<std::string> Words(Rng& rng, size_t n) {
  std::vector<std::string> v(n);
  for (auto& w : v) w = Word(rng);
  return v;
}

}  // namespace

Expectations TestExpectations() {
  Expectations e;
  e.run_id = kRunId;
  e.dims = kDims;
  return e;
}

TransitionChunk RandomChunk(Rng& rng, const ExpectedDims& dims, int max_steps) {
  TransitionChunk m;
  m.utime = NonNegative(rng);
  m.run_id = kRunId;
  m.actor_id = Int(rng, 0, 15);
  m.actor_incarnation = Any64(rng);
  m.seq = NonNegative(rng);
  m.env_name = Word(rng);
  m.config_hash = Any64(rng);
  m.learner_incarnation = Any64(rng);
  m.weights_version = Int(rng, -1, 1000);
  m.actor_steps = NonNegative(rng);
  m.obs_dim = dims.obs_dim;
  m.context_dim = dims.context_dim;
  m.goal_dim = dims.goal_dim;
  m.action_dim = dims.action_dim;
  const int steps = Int(rng, 1, max_steps);
  const int num_info = Int(rng, 0, 3);
  m.Resize(steps, num_info);
  m.obs = Floats(rng, m.obs.size());
  m.next_obs = Floats(rng, m.next_obs.size());
  m.context = Floats(rng, m.context.size());
  m.next_context = Floats(rng, m.next_context.size());
  m.goal = Floats(rng, m.goal.size());
  m.action = Floats(rng, m.action.size());
  m.reward = Floats(rng, m.reward.size());
  for (auto& s : m.episode_step) s = Int(rng, 0, 999);
  for (auto& e : m.episode_index) e = NonNegative(rng);
  m.period_start = Flags(rng, m.period_start.size());
  m.subgoal_tested = Flags(rng, m.subgoal_tested.size());
  m.done = Flags(rng, m.done.size());
  m.truncated = Flags(rng, m.truncated.size());
  m.info_names = Words(rng, static_cast<size_t>(num_info));
  m.info = Floats(rng, m.info.size());
  return m;
}

WeightsFragment RandomFragment(Rng& rng) {
  WeightsFragment m;
  m.utime = NonNegative(rng);
  m.run_id = kRunId;
  m.learner_incarnation = Any64(rng);
  m.version = Int(rng, 1, 100000);
  m.learner_steps = NonNegative(rng);
  m.config_hash = Any64(rng);
  const int nets = Int(rng, 1, 3);
  m.net_names = Words(rng, static_cast<size_t>(nets));
  int64_t floats = 0;
  for (int i = 0; i < nets; ++i) {
    m.net_params.push_back(Int(rng, 0, 40));
    floats += m.net_params.back();
  }
  m.total_bytes = floats * 4;
  m.fragment_count = Int(rng, 1, 5);
  m.fragment_index = Int(rng, 0, m.fragment_count - 1);
  m.payload_checksum = Any64(rng);
  m.payload.resize(static_cast<size_t>(Int(rng, 0, static_cast<int>(m.total_bytes))));
  for (auto& b : m.payload) b = static_cast<uint8_t>(rng.Below(256));
  return m;
}

EpisodeSummary RandomEpisode(Rng& rng) {
  EpisodeSummary m;
  m.utime = NonNegative(rng);
  m.run_id = kRunId;
  m.actor_id = Int(rng, -1, 15);
  m.actor_incarnation = Any64(rng);
  m.is_eval = rng.Below(2) == 1;
  m.episode_index = NonNegative(rng);
  m.learner_incarnation = Any64(rng);
  m.weights_version = Int(rng, -1, 1000);
  m.learner_steps = NonNegative(rng);
  m.actor_steps = NonNegative(rng);
  m.length = Int(rng, 0, 1000);
  m.episode_return = rng.Normal(0.0, 100.0);
  m.success = rng.Below(2) == 1;
  m.truncated = rng.Below(2) == 1;
  m.target_index = Int(rng, -1, 2);
  const int n = Int(rng, 0, 4);
  m.info_names = Words(rng, static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) m.info.push_back(rng.Normal());
  return m;
}

Metrics RandomMetrics(Rng& rng) {
  Metrics m;
  m.utime = NonNegative(rng);
  m.run_id = kRunId;
  m.learner_incarnation = Any64(rng);
  m.steps = NonNegative(rng);
  m.episodes = NonNegative(rng);
  m.updates_worker = NonNegative(rng);
  m.updates_manager = NonNegative(rng);
  m.weights_version = Int(rng, 0, 1000);
  m.steps_per_s = rng.Uniform(0.0, 5000.0);
  m.updates_per_s = rng.Uniform(0.0, 5000.0);
  m.replay_size = NonNegative(rng);
  m.lambda = rng.Uniform(0.0, 2.0);
  m.q_worker = rng.Normal(-5.0, 3.0);
  const int n = Int(rng, 0, 5);
  m.names = Words(rng, static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) m.values.push_back(rng.Normal());
  return m;
}

Heartbeat RandomHeartbeat(Rng& rng) {
  static const char* kRoles[] = {"learner", "actor", "eval", "coordinator"};
  static const char* kStates[] = {"starting", "running", "waiting", "stopping"};
  Heartbeat m;
  m.utime = NonNegative(rng);
  m.run_id = kRunId;
  m.role = kRoles[rng.Below(4)];
  m.actor_id = Int(rng, -1, 15);
  m.incarnation = Any64(rng);
  m.pid = Int(rng, 1, 1 << 22);
  m.hostname = Word(rng);
  m.state = kStates[rng.Below(4)];
  m.env_name = Word(rng);
  m.config_hash = Any64(rng);
  m.obs_dim = Int(rng, 0, 30);
  m.context_dim = Int(rng, 0, 30);
  m.goal_dim = Int(rng, 0, 30);
  m.action_dim = Int(rng, 0, 30);
  m.steps = NonNegative(rng);
  m.weights_version = Int(rng, -1, 1000);
  m.rss_mb = rng.Uniform(1.0, 900.0);
  return m;
}

Control RandomControl(Rng& rng) {
  Control m;
  m.utime = NonNegative(rng);
  m.run_id = kRunId;
  m.learner_incarnation = Any64(rng);
  m.command = static_cast<ControlCommand>(rng.Below(3));
  m.reason = m.command == ControlCommand::kRun ? "" : Word(rng, 30);
  m.learner_steps = NonNegative(rng);
  m.step_limit = NonNegative(rng);
  const int n = Int(rng, 0, 6);
  for (int i = 0; i < n; ++i) {
    m.actor_ids.push_back(i);
    m.actor_incarnations.push_back(Any64(rng));
    m.actor_ingested_steps.push_back(NonNegative(rng));
    m.credit_steps.push_back(NonNegative(rng));
  }
  return m;
}

IngestRecord RandomIngest(Rng& rng) {
  IngestRecord m;
  m.utime = NonNegative(rng);
  m.run_id = kRunId;
  m.learner_incarnation = Any64(rng);
  m.record_index = NonNegative(rng);
  m.learner_steps = NonNegative(rng);
  m.updates_before = Int(rng, 0, 1 << 30);
  m.updates_after = m.updates_before + Int(rng, 0, 1000);
  const int n = Int(rng, 0, 8);
  for (int i = 0; i < n; ++i) {
    m.actor_ids.push_back(Int(rng, 0, 15));
    m.actor_incarnations.push_back(Any64(rng));
    m.seqs.push_back(NonNegative(rng));
  }
  return m;
}

ConfigMessage RandomConfig(Rng& rng) {
  ConfigMessage m;
  m.utime = NonNegative(rng);
  m.run_id = kRunId;
  m.learner_incarnation = Any64(rng);
  m.config_hash = Any64(rng);
  m.lcm_url = "udpm://239.255.76.67:" + std::to_string(Int(rng, 7667, 7700)) + "?ttl=0";
  m.config_toml =
      "[run]\nseed = " + std::to_string(Int(rng, 0, 99)) + "\nenv = \"" + Word(rng) + "\"\n";
  return m;
}

template <>
TransitionChunk RandomMessage<TransitionChunk>(Rng& rng) {
  return RandomChunk(rng, kDims);
}
template <>
WeightsFragment RandomMessage<WeightsFragment>(Rng& rng) {
  return RandomFragment(rng);
}
template <>
EpisodeSummary RandomMessage<EpisodeSummary>(Rng& rng) {
  return RandomEpisode(rng);
}
template <>
Metrics RandomMessage<Metrics>(Rng& rng) {
  return RandomMetrics(rng);
}
template <>
Heartbeat RandomMessage<Heartbeat>(Rng& rng) {
  return RandomHeartbeat(rng);
}
template <>
Control RandomMessage<Control>(Rng& rng) {
  return RandomControl(rng);
}
template <>
IngestRecord RandomMessage<IngestRecord>(Rng& rng) {
  return RandomIngest(rng);
}
template <>
ConfigMessage RandomMessage<ConfigMessage>(Rng& rng) {
  return RandomConfig(rng);
}

}  // namespace cher::transport::testing
