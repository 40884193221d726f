#include "common/transport/weights.h"

#include <algorithm>
#include <bit>
#include <thread>

#include "common/transport/codec.h"
#include "common/transport/lcm_transport.h"
#include "common/util/check.h"

namespace cher::transport {
namespace {

/// How many first-seen incarnations are remembered; older ones rank as new if they reappear.
constexpr size_t kRememberedIncarnations = 32;

bool SameHeader(const WeightsFragment& a, const WeightsFragment& b) {
  return a.learner_incarnation == b.learner_incarnation && a.version == b.version &&
         a.learner_steps == b.learner_steps && a.config_hash == b.config_hash &&
         a.fragment_count == b.fragment_count && a.total_bytes == b.total_bytes &&
         a.payload_checksum == b.payload_checksum && a.net_names == b.net_names &&
         a.net_params == b.net_params && a.run_id == b.run_id;
}

// an empty version still travels as one (empty) fragment so that receivers learn of it
int64_t FragmentCount(int64_t total_bytes, int64_t max_payload) {
  return std::max<int64_t>(1, (total_bytes + max_payload - 1) / max_payload);
}

// Every fragment's header of `weights` but its counts, sizes and checksum.
WeightsFragment FragmentHeader(const WeightsVersion& weights, const std::string& run_id,
                               int64_t utime) {
  WeightsFragment header;
  header.utime = utime;
  header.run_id = run_id;
  header.learner_incarnation = weights.learner_incarnation;
  header.version = weights.version;
  header.learner_steps = weights.learner_steps;
  header.config_hash = weights.config_hash;
  header.net_names = weights.net_names;
  for (const auto& params : weights.net_params) {
    header.net_params.push_back(static_cast<int64_t>(params.size()));
  }
  return header;
}

int64_t PayloadBytes(const WeightsVersion& weights) {
  int64_t floats = 0;
  for (const auto& params : weights.net_params) floats += static_cast<int64_t>(params.size());
  return 4 * floats;
}

}  // namespace

int32_t WeightsFragmentPayload(int configured, const std::string& url,
                               const WeightsVersion& weights, const std::string& run_id,
                               const std::string& channel) {
  const int64_t total = PayloadBytes(weights);
  const int64_t most = Limits{}.max_fragments;
  if (configured > 0) {
    CHER_THROW_UNLESS(FragmentCount(total, configured) <= most,
                      "learner.weights_fragment_bytes = ", configured, " splits a ", total,
                      "-byte weights version into ", FragmentCount(total, configured),
                      " fragments, more than the ", most, " a version may have: ask for at least ",
                      (total + most - 1) / most, " bytes, or \"auto\"");
    return configured;
  }
  if (UrlTtl(url) == 0) return kMaxFragmentPayload;
  // the header's fields are of fixed size but for its strings: the run id and net names
  WeightsFragment header = FragmentHeader(weights, run_id, 0);
  const auto frame = static_cast<int32_t>(
      kFrameDatagramBytes - DatagramBytes(channel, static_cast<int64_t>(Encode(header).size())));
  CHER_THROW_UNLESS(frame >= kMinFragmentPayload, "a weights fragment's header on '", channel,
                    "' leaves ", frame, " bytes of a frame for its payload");
  return static_cast<int32_t>(
      std::min<int64_t>(kMaxFragmentPayload, std::max<int64_t>(frame, (total + most - 1) / most)));
}

int64_t WeightsFragmentCount(const WeightsVersion& weights, int32_t max_payload) {
  return FragmentCount(PayloadBytes(weights), max_payload);
}

int WeightsResendCopies(int configured, const std::string& url) {
  if (configured > 0) return configured;
  return UrlTtl(url) == 0 ? 1 : 3;
}

int WeightsQueueCapacity(int configured, const std::string& url) {
  // a frame-sized payload is a little more than 1 KB whatever the run's names
  const int payload = configured > 0 ? configured : UrlTtl(url) == 0 ? kMaxFragmentPayload : 1024;
  return 512 * ((kMaxFragmentPayload + payload - 1) / payload);
}

uint64_t Fnv1a64(std::span<const uint8_t> bytes) {
  uint64_t hash = 0xcbf29ce484222325ULL;
  for (const uint8_t b : bytes) {
    hash ^= b;
    hash *= 0x100000001b3ULL;
  }
  return hash;
}

std::vector<uint8_t> PackWeights(const WeightsVersion& weights) {
  CHER_THROW_UNLESS(weights.net_names.size() == weights.net_params.size(), "weights version has ",
                    weights.net_names.size(), " net names but ", weights.net_params.size(),
                    " parameter vectors");
  std::vector<uint8_t> payload;
  payload.reserve(static_cast<size_t>(PayloadBytes(weights)));
  for (const auto& params : weights.net_params) {
    for (const float value : params) {
      const auto bits = std::bit_cast<uint32_t>(value);
      for (int shift = 0; shift < 32; shift += 8) {
        payload.push_back(static_cast<uint8_t>(bits >> shift));
      }
    }
  }
  return payload;
}

std::vector<WeightsFragment> SplitWeights(const WeightsVersion& weights, const std::string& run_id,
                                          int64_t utime, int32_t max_payload,
                                          int64_t max_total_bytes) {
  CHER_THROW_UNLESS(max_payload >= 1 && max_payload <= kMaxFragmentPayload,
                    "fragment payload limit is ", max_payload, " bytes, expected 1..",
                    kMaxFragmentPayload);
  CHER_THROW_UNLESS(weights.version >= 1, "weights version is ", weights.version,
                    ", expected >= 1");
  const std::vector<uint8_t> payload = PackWeights(weights);
  const auto total = static_cast<int64_t>(payload.size());
  CHER_THROW_UNLESS(total <= max_total_bytes, "weights version ", weights.version, " is ", total,
                    " bytes, expected <= ", max_total_bytes);
  const int64_t count = FragmentCount(total, max_payload);
  CHER_THROW_UNLESS(count <= Limits{}.max_fragments, "weights version needs ", count,
                    " fragments, expected <= ", Limits{}.max_fragments);

  WeightsFragment header = FragmentHeader(weights, run_id, utime);
  header.fragment_count = static_cast<int32_t>(count);
  header.total_bytes = total;
  header.payload_checksum = static_cast<int64_t>(Fnv1a64(payload));

  std::vector<WeightsFragment> fragments(static_cast<size_t>(count), header);
  for (int64_t i = 0; i < count; ++i) {
    WeightsFragment& f = fragments[static_cast<size_t>(i)];
    f.fragment_index = static_cast<int32_t>(i);
    const int64_t begin = i * max_payload;
    const int64_t end = std::min(total, begin + max_payload);
    f.payload.assign(payload.begin() + begin, payload.begin() + end);
  }
  return fragments;
}

WeightsReassembler::WeightsReassembler(Options options) : options_(options) {
  CHER_THROW_UNLESS(options_.max_pending >= 1, "max_pending is ", options_.max_pending,
                    ", expected >= 1");
}

std::optional<int64_t> WeightsReassembler::current_incarnation() const {
  if (!current_) return std::nullopt;
  return current_incarnation_;
}

std::optional<int64_t> WeightsReassembler::current_version() const {
  if (!current_) return std::nullopt;
  return current_->version;
}

size_t WeightsReassembler::pending_bytes() const {
  size_t bytes = 0;
  for (const Assembly& a : pending_) bytes += a.bytes_held;
  return bytes;
}

uint64_t WeightsReassembler::RankOf(int64_t incarnation) {
  for (const auto& [inc, rank] : seen_) {
    if (inc == incarnation) return rank;
  }
  seen_.emplace_back(incarnation, next_rank_++);
  // forget the oldest incarnation, but never the current one
  if (seen_.size() > kRememberedIncarnations) {
    const auto victim = std::find_if(seen_.begin(), seen_.end(), [this](const auto& entry) {
      return !(current_ && entry.first == current_incarnation_);
    });
    seen_.erase(victim);
  }
  return seen_.back().second;
}

std::optional<WeightsVersion> WeightsReassembler::Add(const WeightsFragment& f) {
  // re-check here so that a fragment from anywhere cannot break the bounds below
  Expectations any;
  any.limits.max_weights_bytes = options_.max_total_bytes;
  if (auto error = CheckMessage(f, any)) {
    ++stats_.rejected_fragments;
    last_problem_ = error->message;
    return std::nullopt;
  }
  const Key key{RankOf(f.learner_incarnation), f.version};
  if (current_ && key <= *current_) {
    ++stats_.stale_fragments;
    return std::nullopt;
  }

  auto it = std::find_if(pending_.begin(), pending_.end(),
                         [&key](const Assembly& a) { return a.key == key; });
  if (it == pending_.end()) {
    if (static_cast<int>(pending_.size()) >= options_.max_pending) {
      auto oldest =
          std::min_element(pending_.begin(), pending_.end(),
                           [](const Assembly& a, const Assembly& b) { return a.key < b.key; });
      if (key < oldest->key) {
        // older than everything in progress: never worth evicting a newer version for it
        ++stats_.stale_fragments;
        return std::nullopt;
      }
      pending_.erase(oldest);
      ++stats_.versions_dropped;
    }
    Assembly fresh;
    fresh.key = key;
    fresh.header = f;
    fresh.header.payload.clear();
    fresh.parts.resize(static_cast<size_t>(f.fragment_count));
    fresh.have.assign(static_cast<size_t>(f.fragment_count), false);
    pending_.push_back(std::move(fresh));
    it = pending_.end() - 1;
  }

  Assembly& a = *it;
  if (!SameHeader(a.header, f)) {
    ++stats_.rejected_fragments;
    last_problem_ = "weights fragment " + std::to_string(f.fragment_index) + " of version " +
                    std::to_string(f.version) + " disagrees with the version's other fragments";
    return std::nullopt;
  }
  const auto index = static_cast<size_t>(f.fragment_index);
  if (a.have[index]) {
    ++stats_.duplicate_fragments;
    return std::nullopt;
  }
  if (a.bytes_held + f.payload.size() > static_cast<size_t>(a.header.total_bytes)) {
    ++stats_.rejected_fragments;
    last_problem_ = "weights version " + std::to_string(f.version) + " fragments hold more than " +
                    "its total_bytes " + std::to_string(a.header.total_bytes);
    return std::nullopt;
  }
  a.parts[index] = f.payload;
  a.have[index] = true;
  a.bytes_held += f.payload.size();
  ++a.parts_held;
  if (a.parts_held < a.header.fragment_count) return std::nullopt;

  Assembly done = std::move(a);
  pending_.erase(it);
  return Complete(std::move(done));
}

std::optional<WeightsVersion> WeightsReassembler::Complete(Assembly a) {
  const WeightsFragment& h = a.header;
  if (a.bytes_held != static_cast<size_t>(h.total_bytes)) {
    ++stats_.checksum_failures;
    last_problem_ = "weights version " + std::to_string(h.version) + " fragments hold " +
                    std::to_string(a.bytes_held) + " bytes, expected total_bytes " +
                    std::to_string(h.total_bytes);
    return std::nullopt;
  }
  // checksum over the parts in index order, without joining them
  uint64_t hash = 0xcbf29ce484222325ULL;
  for (const auto& part : a.parts) {
    for (const uint8_t b : part) {
      hash ^= b;
      hash *= 0x100000001b3ULL;
    }
  }
  if (hash != static_cast<uint64_t>(h.payload_checksum)) {
    ++stats_.checksum_failures;
    last_problem_ = "weights version " + std::to_string(h.version) + " payload checksum is " +
                    std::to_string(hash) + ", expected " +
                    std::to_string(static_cast<uint64_t>(h.payload_checksum));
    return std::nullopt;
  }

  // unpack little-endian floats across part boundaries
  WeightsVersion out;
  out.learner_incarnation = h.learner_incarnation;
  out.version = h.version;
  out.learner_steps = h.learner_steps;
  out.config_hash = h.config_hash;
  out.net_names = h.net_names;
  out.net_params.resize(h.net_params.size());
  size_t part = 0, offset = 0;
  auto next_byte = [&]() -> uint32_t {
    while (offset >= a.parts[part].size()) {
      ++part;
      offset = 0;
    }
    return a.parts[part][offset++];
  };
  for (size_t n = 0; n < h.net_params.size(); ++n) {
    auto& params = out.net_params[n];
    params.resize(static_cast<size_t>(h.net_params[n]));
    for (float& value : params) {
      uint32_t bits = 0;
      for (int shift = 0; shift < 32; shift += 8) bits |= next_byte() << shift;
      value = std::bit_cast<float>(bits);
    }
  }

  current_ = a.key;
  current_incarnation_ = h.learner_incarnation;
  ++stats_.versions_completed;
  DropOlderThan(a.key);
  return out;
}

void WeightsReassembler::DropOlderThan(Key key) {
  const auto before = pending_.size();
  std::erase_if(pending_, [&key](const Assembly& a) { return a.key < key; });
  stats_.versions_dropped += static_cast<int64_t>(before - pending_.size());
}

void PublishFragments(Transport& transport, const std::string& channel,
                      const std::vector<WeightsFragment>& fragments,
                      std::chrono::microseconds gap) {
  size_t since_gap = 0;
  for (const WeightsFragment& fragment : fragments) {
    if (since_gap >= kBytesBetweenGaps) {
      std::this_thread::sleep_for(gap);
      since_gap = 0;
    }
    transport.Publish(channel, Encode(fragment));
    since_gap += fragment.payload.size();
  }
}

}  // namespace cher::transport
