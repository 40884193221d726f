#pragma once
/// @file
/// What a live run says on its bus, as an observer on another host hears it: the learner's
/// HEARTBEAT (its host, incarnation, config hash, steps) and CONTROL (a stop and its reason), and
/// each actor's HEARTBEAT. `cher-coordinator actors` listens before it starts anything (is the
/// run live, are its ids free) and while its actors run (when did the learner speak last).

#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>

#include "common/messages/messages.h"
#include "common/transport/transport.h"

namespace cher::coordinator {

/// The newest heartbeat of one process, and when (monotonic seconds) it was heard.
struct HeardProcess {
  Heartbeat heartbeat;
  double heard_at_s = 0.0;
};

/// Listens to one run's HEARTBEAT and CONTROL streams on a transport; messages of other runs and
/// ones that fail their checks are left out.
class RunListener {
 public:
  /// Subscribes on `transport` to the channels of `run_id`. @pre `transport` outlives this.
  RunListener(transport::Transport* transport, const std::string& run_id);
  ~RunListener();
  RunListener(const RunListener&) = delete;
  RunListener& operator=(const RunListener&) = delete;

  /// Handles what the transport holds, waiting up to `timeout_ms` for the first message.
  void Poll(int timeout_ms);
  /// Polls until `seconds` have passed.
  void ListenFor(double seconds);

  /// The learner's newest heartbeat, once one was heard.
  const std::optional<HeardProcess>& learner() const { return learner_; }
  /// When the learner last spoke (a heartbeat or CONTROL), in monotonic seconds; none yet: 0.
  double learner_heard_at_s() const { return learner_heard_at_s_; }
  /// Whether the learner has said stop (CONTROL stop, or a heartbeat in state "stopping").
  bool learner_stopped() const { return learner_stopped_; }
  /// The reason its CONTROL stop gave ("steps reached", ...); empty before one.
  const std::string& stop_reason() const { return stop_reason_; }
  /// Each training actor's newest heartbeat, by actor id (the eval actor's left out).
  const std::map<int32_t, HeardProcess>& actors() const { return actors_; }

 private:
  void OnHeartbeat(std::span<const uint8_t> bytes);
  void OnControl(std::span<const uint8_t> bytes);
  void Stopped(int64_t incarnation, const std::string& reason);

  transport::Transport* transport_;
  std::string run_id_;
  transport::SubscriptionId heartbeats_ = 0, control_ = 0;
  std::optional<HeardProcess> learner_;
  double learner_heard_at_s_ = 0.0;
  bool learner_stopped_ = false;
  int64_t stopped_incarnation_ = 0;
  std::string stop_reason_;
  std::map<int32_t, HeardProcess> actors_;
};

}  // namespace cher::coordinator
