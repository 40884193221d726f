#include "learner/broadcaster.h"

#include <unistd.h>

#include <thread>

#include "common/transport/weights.h"
#include "common/util/process.h"

namespace cher::learner {

namespace t = cher::transport;

Broadcaster::Broadcaster(const config::RunConfig& config, int64_t incarnation, int64_t config_hash,
                         t::Transport* transport, const WeightsVersion& policy)
    : config_(config),
      incarnation_(incarnation),
      config_hash_(config_hash),
      transport_(transport),
      fragment_payload_(t::WeightsFragmentPayload(
          config.learner.weights_fragment_bytes, config.run.lcm_url, policy, config.run.run_id,
          // the longer of the two weights channels, so that a fragment fits a frame on either
          t::ChannelName(config.run.run_id, t::Stream::kEvalWeights))),
      fragments_per_version_(t::WeightsFragmentCount(policy, fragment_payload_)),
      resend_copies_(
          t::WeightsResendCopies(config.learner.weights_resend_copies, config.run.lcm_url)) {}

int64_t Broadcaster::PublishWeights(WeightsVersion weights, int64_t learner_steps) {
  weights.learner_incarnation = incarnation_;
  weights.version = ++version_;
  weights.learner_steps = learner_steps;
  weights.config_hash = config_hash_;
  last_fragments_ = t::SplitWeights(weights, config_.run.run_id, NowUtime(), fragment_payload_);
  t::PublishFragments(*transport_, t::ChannelName(config_.run.run_id, t::Stream::kWeights),
                      last_fragments_);
  return version_;
}

void Broadcaster::PublishEvalWeights(WeightsVersion weights) {
  weights.learner_incarnation = incarnation_;
  weights.config_hash = config_hash_;
  t::PublishFragments(*transport_, t::ChannelName(config_.run.run_id, t::Stream::kEvalWeights),
                      t::SplitWeights(weights, config_.run.run_id, NowUtime(), fragment_payload_));
}

void Broadcaster::ResendWeights() {
  const std::string channel = t::ChannelName(config_.run.run_id, t::Stream::kWeights);
  for (int copy = 0; copy < resend_copies_; ++copy) {
    if (copy > 0) std::this_thread::sleep_for(t::kFragmentGap);
    t::PublishFragments(*transport_, channel, last_fragments_);
  }
}

void Broadcaster::PublishControl(ControlCommand command, const std::string& reason,
                                 int64_t learner_steps, const ActorTable& actors) {
  Control control;
  control.utime = NowUtime();
  control.run_id = config_.run.run_id;
  control.learner_incarnation = incarnation_;
  control.command = command;
  control.reason = reason;
  control.learner_steps = learner_steps;
  control.step_limit = config_.run.steps;
  actors.FillControl(config_.learner.credit_steps, &control);
  Publish(t::Stream::kControl, control);
}

void Broadcaster::PublishHeartbeat(const char* state, const rl::TaskShape& shape,
                                   int64_t learner_steps) {
  Heartbeat hb;
  hb.utime = NowUtime();
  hb.run_id = config_.run.run_id;
  hb.role = "learner";
  hb.actor_id = -1;
  hb.incarnation = incarnation_;
  hb.pid = static_cast<int32_t>(::getpid());
  hb.hostname = HostName();
  hb.state = state;
  hb.env_name = config_.run.env;
  hb.config_hash = config_hash_;
  hb.obs_dim = shape.obs_dim;
  hb.context_dim = shape.context_dim;
  hb.goal_dim = shape.goal_dim;
  hb.action_dim = shape.action_dim;
  hb.steps = learner_steps;
  hb.weights_version = version_;
  hb.rss_mb = ResidentMb();
  Publish(t::Stream::kHeartbeat, hb);
}

std::vector<uint8_t> Broadcaster::PublishConfig(int64_t* utime) {
  ConfigMessage message;
  message.utime = NowUtime();
  message.run_id = config_.run.run_id;
  message.learner_incarnation = incarnation_;
  message.config_hash = config_hash_;
  message.lcm_url = transport_->url();
  message.config_toml = config::ToToml(config_);
  *utime = message.utime;
  return Publish(t::Stream::kConfig, message);
}

}  // namespace cher::learner
