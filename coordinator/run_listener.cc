#include "coordinator/run_listener.h"

#include <algorithm>

#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/util/supervisor.h"

namespace cher::coordinator {
namespace t = cher::transport;

RunListener::RunListener(t::Transport* transport, const std::string& run_id)
    : transport_(transport), run_id_(run_id) {
  heartbeats_ = transport_->Subscribe(
      t::ChannelName(run_id, t::Stream::kHeartbeat),
      [this](const std::string&, std::span<const uint8_t> bytes) { OnHeartbeat(bytes); });
  control_ = transport_->Subscribe(
      t::ChannelName(run_id, t::Stream::kControl),
      [this](const std::string&, std::span<const uint8_t> bytes) { OnControl(bytes); });
}

RunListener::~RunListener() {
  transport_->Unsubscribe(heartbeats_);
  transport_->Unsubscribe(control_);
}

void RunListener::Poll(int timeout_ms) {
  // the first wait may block; then drain what else is queued without waiting
  if (!transport_->HandleTimeout(timeout_ms)) return;
  for (int i = 0; i < 1000 && transport_->HandleTimeout(0); ++i) {
  }
}

void RunListener::ListenFor(double seconds) {
  const double until = MonotonicSeconds() + seconds;
  for (double now = MonotonicSeconds(); now < until; now = MonotonicSeconds()) {
    Poll(static_cast<int>(std::min(100.0, (until - now) * 1000.0)) + 1);
  }
}

void RunListener::OnHeartbeat(std::span<const uint8_t> bytes) {
  t::Expectations expect;
  expect.run_id = run_id_;
  auto decoded = t::Decode<Heartbeat>(bytes, expect);
  if (!decoded) return;
  HeardProcess heard{std::move(decoded).value(), MonotonicSeconds()};
  if (heard.heartbeat.role == "learner") {
    learner_heard_at_s_ = heard.heard_at_s;
    const Heartbeat& hb = heard.heartbeat;
    if (hb.state == "stopping") Stopped(hb.incarnation, "");
    // a new learner incarnation at work (a resume) takes the run up again
    if (hb.state == "running" && learner_stopped_ && hb.incarnation != stopped_incarnation_) {
      learner_stopped_ = false;
      stop_reason_.clear();
    }
    learner_ = std::move(heard);
  } else if (heard.heartbeat.role == "actor") {
    actors_[heard.heartbeat.actor_id] = std::move(heard);
  }
}

void RunListener::OnControl(std::span<const uint8_t> bytes) {
  t::Expectations expect;
  expect.run_id = run_id_;
  auto decoded = t::Decode<Control>(bytes, expect);
  if (!decoded) return;
  learner_heard_at_s_ = MonotonicSeconds();
  const Control& control = decoded.value();
  if (control.command == ControlCommand::kStop) {
    Stopped(control.learner_incarnation, control.reason);
  }
}

void RunListener::Stopped(int64_t incarnation, const std::string& reason) {
  learner_stopped_ = true;
  stopped_incarnation_ = incarnation;
  if (!reason.empty()) stop_reason_ = reason;
}

}  // namespace cher::coordinator
