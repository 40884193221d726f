#pragma once
/// @file
/// Policy weights on the wire: a WeightsVersion is split into fragments of at most
/// kMaxFragmentPayload bytes (the float32 little-endian parameters of each named net, in order,
/// with an FNV-1a 64 checksum of the whole payload), and reassembled by actors in any arrival
/// order. Versions are ordered by (learner incarnation, version): a learner incarnation first
/// seen later is newer whatever its version numbers, so a learner resumed from an older
/// checkpoint is followed.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "common/messages/messages.h"
#include "common/transport/frame_fit.h"
#include "common/transport/transport.h"
#include "common/transport/validation.h"

namespace cher::transport {

/// FNV-1a 64-bit hash of `bytes` (offset basis 0xcbf29ce484222325, prime 0x100000001b3).
uint64_t Fnv1a64(std::span<const uint8_t> bytes);

/// The whole payload of a version: every net's parameters as float32 little-endian, in order.
std::vector<uint8_t> PackWeights(const WeightsVersion& weights);

/// Splits a version into fragments of at most `max_payload` payload bytes, every fragment
/// carrying the version's header (run, incarnation, version, nets, total size, checksum).
/// @pre 1 <= max_payload <= kMaxFragmentPayload, net_names and net_params of equal length.
/// @throws cher::Error when a precondition fails or the payload is over `max_total_bytes`.
std::vector<WeightsFragment> SplitWeights(const WeightsVersion& weights, const std::string& run_id,
                                          int64_t utime, int32_t max_payload = kMaxFragmentPayload,
                                          int64_t max_total_bytes = Limits{}.max_weights_bytes);

/// The payload each fragment of versions like `weights` carries on `channel` of a run on `url`:
/// `configured` when set (> 0; learner.weights_fragment_bytes); on a ttl=0 URL
/// kMaxFragmentPayload (loopback carries 64 KB datagrams whole); on ttl >= 1 the largest payload
/// whose whole datagram (LCM's 8-byte header, the channel name, the encoded fragment) fits one
/// Ethernet frame, or, for a version that would then need more than Limits::max_fragments, the
/// smallest payload that stays within them.
/// @throws cher::Error when a configured payload splits the version into more than
/// Limits::max_fragments.
int32_t WeightsFragmentPayload(int configured, const std::string& url,
                               const WeightsVersion& weights, const std::string& run_id,
                               const std::string& channel);

/// The fragments a version of `weights`' shape takes at `max_payload` bytes each (one at least).
int64_t WeightsFragmentCount(const WeightsVersion& weights, int32_t max_payload);

/// Copies of the newest version each resend sends back to back: `configured` when set (> 0;
/// learner.weights_resend_copies), else 1 on a ttl=0 URL and 3 on ttl >= 1, where a version of a
/// thousand frame-sized fragments seldom arrives whole from one copy.
int WeightsResendCopies(int configured, const std::string& url);

/// Messages an actor's WEIGHTS subscription holds between two polls: 512 fragments of 60 KB, or
/// as many smaller ones as hold the same bytes (a version of frame-sized fragments is a thousand
/// messages, and LCM drops what overflows a subscription's queue uncounted).
int WeightsQueueCapacity(int configured, const std::string& url);

/// The bytes after which a broadcast pauses for kFragmentGap.
inline constexpr size_t kBytesBetweenGaps = kMaxFragmentPayload;

/// The pause after every kBytesBetweenGaps bytes of fragments: a 1 MB version then takes about
/// 2 ms to send and never arrives as one burst that overflows a receive buffer.
inline constexpr std::chrono::microseconds kFragmentGap{100};

/// Publishes `fragments` on `channel` in order, pausing `gap` after each kBytesBetweenGaps bytes
/// of payload (the learner's weights broadcast).
/// @throws cher::Error when the transport refuses a fragment.
void PublishFragments(Transport& transport, const std::string& channel,
                      const std::vector<WeightsFragment>& fragments,
                      std::chrono::microseconds gap = kFragmentGap);

/// What a WeightsReassembler has seen, for the counters actors report.
struct ReassemblyStats {
  int64_t versions_completed = 0;  ///< versions assembled, verified and returned
  int64_t versions_dropped = 0;    ///< incomplete versions given up for a newer one
  /// fragments of a version no newer than the current one: a resend of the version held, or
  /// one older
  int64_t stale_fragments = 0;
  int64_t duplicate_fragments = 0;  ///< fragments already held
  int64_t rejected_fragments = 0;   ///< fragments failing CheckMessage or their version's header
  int64_t checksum_failures = 0;    ///< complete versions whose size or checksum was wrong

  bool operator==(const ReassemblyStats&) const = default;
};

/// Reassembles weights fragments into versions. Fragments may come in any order, duplicated or
/// with some lost: a version is returned once all its fragments are held and its checksum holds;
/// when a version completes, every older incomplete one is dropped. At most `max_pending`
/// versions are assembled at once and each holds no more than its declared total_bytes, itself
/// capped by `max_total_bytes`, so memory stays bounded whatever arrives. Not thread-safe.
class WeightsReassembler {
 public:
  /// Bounds on what the reassembler holds.
  struct Options {
    int64_t max_total_bytes = Limits{}.max_weights_bytes;  ///< largest version accepted (bytes)
    int max_pending = 3;  ///< versions assembled at once; the oldest is dropped beyond this
  };

  /// A reassembler that has delivered nothing yet.
  WeightsReassembler() : WeightsReassembler(Options{}) {}
  /// A reassembler with the given bounds; @pre max_pending >= 1.
  explicit WeightsReassembler(Options options);

  /// Takes one fragment (already checked by the safe decoder, or checked here). Returns the
  /// version it completes, if any, when that version is newer than the last one returned.
  std::optional<WeightsVersion> Add(const WeightsFragment& fragment);

  /// Forgets which version was returned last, so that any version, the same one included, is
  /// returned again once complete: the eval actor plays each request the learner repeats.
  void ForgetCurrent() { current_.reset(); }
  /// Learner incarnation of the last version returned, if any.
  std::optional<int64_t> current_incarnation() const;
  /// Version number of the last version returned, if any.
  std::optional<int64_t> current_version() const;
  /// Versions currently being assembled.
  size_t pending_versions() const { return pending_.size(); }
  /// Payload bytes currently held by incomplete versions.
  size_t pending_bytes() const;
  /// Counters since construction.
  const ReassemblyStats& stats() const { return stats_; }
  /// Why the last fragment was rejected or the last complete version failed; empty if none.
  const std::string& last_problem() const { return last_problem_; }

 private:
  /// A version's place in the order: (first-seen rank of its incarnation, version).
  struct Key {
    uint64_t rank = 0;
    int64_t version = 0;
    auto operator<=>(const Key&) const = default;
  };

  struct Assembly {
    Key key;
    WeightsFragment header;  // the first fragment seen, without its payload
    std::vector<std::vector<uint8_t>> parts;
    std::vector<bool> have;
    int32_t parts_held = 0;
    size_t bytes_held = 0;
  };

  uint64_t RankOf(int64_t incarnation);
  std::optional<WeightsVersion> Complete(Assembly assembly);
  void DropOlderThan(Key key);

  Options options_;
  std::deque<std::pair<int64_t, uint64_t>> seen_;  // incarnation, rank, in first-seen order
  uint64_t next_rank_ = 0;
  std::optional<Key> current_;
  int64_t current_incarnation_ = 0;
  std::vector<Assembly> pending_;
  ReassemblyStats stats_;
  std::string last_problem_;
};

}  // namespace cher::transport
