#pragma once
// Test helper: writes LCM eventlogs of cher messages with LCM's own writer.
#include <lcm/eventlog.h>

#include <cstdint>
#include <string>
#include <vector>

#include "common/config/run_config.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/util/check.h"

namespace cher::inspect::testing {

/// An LCM eventlog being written; records each event's byte offset.
class LogWriter {
 public:
  explicit LogWriter(const std::string& path) : log_(lcm_eventlog_create(path.c_str(), "w")) {
    CHER_THROW_UNLESS(log_ != nullptr, "cannot write ", path);
  }
  ~LogWriter() { Close(); }
  void Close() {
    if (log_) lcm_eventlog_destroy(log_);
    log_ = nullptr;
  }
  void Write(const std::string& channel, const std::vector<uint8_t>& bytes, int64_t utime) {
    offsets.push_back(ftello(log_->f));
    lcm_eventlog_event_t event{};
    event.timestamp = utime;
    event.channellen = static_cast<int32_t>(channel.size());
    event.datalen = static_cast<int32_t>(bytes.size());
    event.channel = const_cast<char*>(channel.c_str());
    event.data = const_cast<uint8_t*>(bytes.data());
    CHER_THROW_UNLESS(lcm_eventlog_write_event(log_, &event) == 0, "write failed");
  }
  std::vector<int64_t> offsets;

 private:
  lcm_eventlog_t* log_;
};

inline TransitionChunk Chunk(const std::string& run, int32_t actor, int64_t incarnation,
                             int64_t seq) {
  TransitionChunk c;
  c.run_id = run;
  c.actor_id = actor;
  c.actor_incarnation = incarnation;
  c.seq = seq;
  c.env_name = "point-maze";
  c.obs_dim = 4;
  c.context_dim = 2;
  c.goal_dim = 2;
  c.action_dim = 2;
  c.Resize(5, 0);
  return c;
}

/// The CONFIG message of a CHER run `run` on the point task's sizes (those of Chunk: obs 4,
/// context 2, goal 2 within ±4, action 2 within ±1), as a learner journals it first.
inline ConfigMessage PointTaskConfig(const std::string& run) {
  envs::EnvSpec spec;
  spec.name = "point-maze";
  spec.obs_dim = 4;
  spec.context_dim = 2;
  spec.action_low = {-1.0, -1.0};
  spec.action_high = {1.0, 1.0};
  spec.goal_indices = {0, 1};
  spec.goal_low = {-4.0, -4.0};
  spec.goal_high = {4.0, 4.0};
  spec.horizon = 50;
  spec.info_names = {"success"};
  config::RunConfig c;
  c.run.env = "point-maze";
  c.run.algo = "cher";
  c.run.run_id = run;
  c.algo.algo = rl::Algo::kCher;
  config::Resolve(spec, &c);
  ConfigMessage config;
  config.run_id = run;
  config.config_toml = config::ToToml(c);
  config.config_hash = config::ConfigHash(c);
  return config;
}

inline Metrics SomeMetrics(const std::string& run, int64_t steps) {
  Metrics m;
  m.run_id = run;
  m.learner_incarnation = 77;
  m.steps = steps;
  m.updates_worker = steps / 2;
  m.lambda = 0.5;
  m.names = {"critic_loss_worker", "rss_mb"};
  m.values = {0.25, 100.0};
  return m;
}

}  // namespace cher::inspect::testing
