#pragma once
/// @file
/// `cher-inspect live`: a once-a-second view of a running run from its LCM traffic — per actor
/// its chunk and step rates, weights staleness, last episode return and state; the learner's
/// update rate, replay fill, losses, λ and q_worker; the last evaluation. In a terminal the view
/// redraws in place; otherwise it prints plain `live ...` lines, one per process per period.

#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>

#include "common/messages/messages.h"
#include "common/transport/validation.h"

namespace cher::inspect {

/// What the view knows, built from decoded messages.
class LiveView {
 public:
  /// Watches `run_id` (empty: every run heard).
  explicit LiveView(std::string run_id);

  /// Takes one received message; anything that fails the safe decode is counted, never trusted.
  void Handle(const std::string& channel, std::span<const uint8_t> bytes);

  /// The view at `now_utime` (microseconds since the Unix epoch); rates are over the time since
  /// the previous Render. `terminal` chooses the redrawn table over plain lines.
  std::string Render(int64_t now_utime, bool terminal);

  /// Messages rejected by the safe decoder so far.
  int64_t rejected() const { return rejected_.total(); }

 private:
  struct Process {
    std::string role;  // "actor" or "eval"
    int32_t actor_id = -1;
    int64_t incarnation = 0;
    std::string state = "?";
    int64_t first_heard_utime = 0;
    int64_t steps = 0, weights_version = -1;
    int64_t chunks = 0, chunk_steps = 0;  // totals heard
    int64_t chunks_at_render = 0, chunk_steps_at_render = 0;
    int64_t last_chunk_version = -1;
    std::optional<double> last_return;
    double chunks_per_s = 0.0, steps_per_s = 0.0;
  };
  Process& ProcessOf(const std::string& role, int32_t actor_id, int64_t incarnation, int64_t utime);
  void OnHeartbeat(const Heartbeat& hb, int64_t utime);

  std::string run_id_;
  transport::RejectCounts rejected_;
  std::map<std::string, Process> processes_;  // "actor 0", "eval"
  std::optional<Metrics> metrics_;
  std::string learner_state_ = "not heard";
  int64_t learner_version_ = 0;
  int64_t buffer_transitions_ = 0;  // from CONFIG
  std::string runs_heard_;
  // the newest evaluation heard: its version, episodes and successes
  int64_t eval_version_ = -1, eval_episodes_ = 0, eval_successes_ = 0;
  std::optional<bool> eval_last_success_;
  int64_t last_render_utime_ = 0;
};

/// Options of `cher-inspect live`.
struct LiveOptions {
  std::string url;
  std::string run_id;       ///< empty: every run on the URL
  double duration_s = 0.0;  ///< 0: until interrupted
  double period_s = 1.0;
  bool terminal = false;  ///< redraw in place (stdout is a terminal)
};

/// Runs the view on LCM until the duration passes or a stop signal arrives. Returns 0.
/// @throws cher::Error when LCM cannot start.
int RunLive(const LiveOptions& options);

}  // namespace cher::inspect
