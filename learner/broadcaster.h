#pragma once
/// @file
/// What a learner says on LCM (DESIGN.md §4): its weights versions (split into fragments and
/// re-sent), CONTROL (the command and each actor's credit), its HEARTBEAT, CONFIG and METRICS,
/// and each ingest record. It knows the run's identity; the learner decides what and when.

#include <cstdint>
#include <string>
#include <vector>

#include "common/config/run_config.h"
#include "common/messages/messages.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/transport/transport.h"
#include "learner/actor_table.h"

namespace cher::learner {

/// The learner's publishing side.
class Broadcaster {
 public:
  /// Publishes on `transport` for the run of `config`, as learner `incarnation`, weights of the
  /// shape of `policy` (which sizes their fragments for the URL:
  /// transport::WeightsFragmentPayload).
  /// @pre `config` and `transport` outlive the broadcaster.
  /// @throws cher::Error when learner.weights_fragment_bytes cuts `policy` into too many fragments.
  Broadcaster(const config::RunConfig& config, int64_t incarnation, int64_t config_hash,
              transport::Transport* transport, const WeightsVersion& policy);

  /// Publishes `weights` (the policies' parameters) as the next version, made at
  /// `learner_steps`, its fragments paced so that none floods a receive buffer.
  /// @returns that version's number.
  int64_t PublishWeights(WeightsVersion weights, int64_t learner_steps);
  /// Sends the newest version's fragments again, resend_copies() times back to back: a lost
  /// fragment costs only until then, and an actor whose link loses some of every copy completes
  /// the version from the copies together.
  void ResendWeights();
  /// Sends `weights`, the policy owed the evaluation at grid step weights.learner_steps, to the
  /// eval actor (EVAL_WEIGHTS) as this incarnation's, whichever incarnation took it.
  void PublishEvalWeights(WeightsVersion weights);
  /// The newest version published (0 before the first).
  int64_t version() const { return version_; }
  /// Payload bytes of each weights fragment, and the fragments a version of the policy takes.
  int32_t fragment_payload() const { return fragment_payload_; }
  int64_t fragments_per_version() const { return fragments_per_version_; }
  /// Copies of the newest version each resend sends.
  int resend_copies() const { return resend_copies_; }

  /// CONTROL: `command` and, from `actors`, every current actor's credit.
  void PublishControl(ControlCommand command, const std::string& reason, int64_t learner_steps,
                      const ActorTable& actors);
  /// The learner's HEARTBEAT in `state` ("running", "stopping").
  void PublishHeartbeat(const char* state, const rl::TaskShape& shape, int64_t learner_steps);
  /// CONFIG: the resolved config as TOML. @returns the message's bytes (the journal's first
  /// event) and fills `utime` with its time.
  std::vector<uint8_t> PublishConfig(int64_t* utime);

  /// Any other message of the run on its stream's channel; @returns the bytes sent.
  template <typename Plain>
  std::vector<uint8_t> Publish(transport::Stream stream, const Plain& message) {
    std::vector<uint8_t> bytes = transport::Encode(message);
    transport_->Publish(transport::ChannelName(config_.run.run_id, stream), bytes);
    return bytes;
  }

 private:
  const config::RunConfig& config_;
  int64_t incarnation_;
  int64_t config_hash_;
  transport::Transport* transport_;
  int64_t version_ = 0;
  int32_t fragment_payload_ = 0;
  int64_t fragments_per_version_ = 0;
  int resend_copies_ = 1;
  std::vector<WeightsFragment> last_fragments_;
};

}  // namespace cher::learner
