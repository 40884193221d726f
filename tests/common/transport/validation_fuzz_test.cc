// Tests common/transport/validation.cc and the safe Decode of codec.cc by mutating thousands of
// valid encodings of every type: flipped bits and bytes, length and dimension fields (found by
// walking the wire format) set negative, huge or off by one, truncations at field boundaries,
// appended junk, NaN/Inf written into float fields, a changed run_id. The safe decoder must
// never throw, accepted messages must be fully consistent, and rejections must carry the reason
// the mutation calls for.
#include <array>
#include <bit>
#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/transport/codec.h"
#include "common/transport/validation.h"
#include "tests/common/transport/alloc_probe.h"
#include "tests/common/transport/sample_messages.h"

namespace cher::transport {
namespace {

using testing::AllocProbe;
using testing::kRunId;
using testing::RandomMessage;
using testing::TestExpectations;

enum class Mutation {
  kFingerprintFlip,    // a bit of the fingerprint: always "fingerprint"
  kBitFlip,            // 1-3 bits anywhere after the fingerprint: anything may happen
  kByteSet,            // one byte after the fingerprint set at random: anything may happen
  kSignFlip,           // the sign bit of a scalar integer: often "range"
  kCountNegative,      // a length, count or dimension made negative: always "length"
  kCountHuge,          // a length, count or dimension made far over every limit: always "length"
  kCountOffByOne,      // a length or count +-1: rejected (almost) always
  kDimensionOffByOne,  // a chunk dimension +-1: always "dimensions"
  kTruncate,           // cut at a field start, inside a field or at its last byte: "truncated"
  kAppend,             // junk after the last field: always "length"
  kNonFinite,          // NaN or +-Inf written into a float element: always "non_finite"
  kRunIdChar,          // one character of run_id changed: always "foreign_run"
};
constexpr int kNumMutations = 12;
constexpr const char* kMutationNames[kNumMutations] = {
    "fingerprint_flip", "bit_flip",       "byte_set", "sign_flip", "count_negative", "count_huge",
    "count_off_by_one", "dim_off_by_one", "truncate", "append",    "non_finite",     "run_id_char"};

/// Outcomes per mutation: one slot per reject reason plus a last one for "accepted".
using Outcomes = std::array<int64_t, kNumRejectReasons + 1>;
constexpr int kAccepted = kNumRejectReasons;

bool IsCountLike(WireKind k) {
  return k == WireKind::kCount || k == WireKind::kDimension || k == WireKind::kStringLength;
}

uint32_t ReadBig32(const std::vector<uint8_t>& b, size_t at) {
  return (uint32_t{b[at]} << 24) | (uint32_t{b[at + 1]} << 16) | (uint32_t{b[at + 2]} << 8) |
         uint32_t{b[at + 3]};
}

void WriteBig(std::vector<uint8_t>& b, size_t at, uint64_t value, size_t size) {
  for (size_t i = 0; i < size; ++i) b[at + i] = static_cast<uint8_t>(value >> (8 * (size - 1 - i)));
}

uint64_t ReadBig(const std::vector<uint8_t>& b, size_t at, size_t size) {
  uint64_t v = 0;
  for (size_t i = 0; i < size; ++i) v = (v << 8) | b[at + i];
  return v;
}

/// Every float element of a valid encoding is finite (read directly from the bytes).
bool AllFloatsFinite(const std::vector<uint8_t>& bytes, const std::vector<WireField>& layout) {
  for (const WireField& f : layout) {
    if (f.kind != WireKind::kFloat32 && f.kind != WireKind::kFloat64) continue;
    for (size_t at = f.offset; at < f.offset + f.size; at += f.element_size) {
      const uint64_t raw = ReadBig(bytes, at, f.element_size);
      const double value = f.kind == WireKind::kFloat32
                               ? std::bit_cast<float>(static_cast<uint32_t>(raw))
                               : std::bit_cast<double>(raw);
      if (!std::isfinite(value)) return false;
    }
  }
  return true;
}

/// Checks of an accepted chunk made here, independently of CheckMessage.
void ExpectSaneAccepted(const TransitionChunk& m) {
  const ExpectedDims want = testing::kDims;
  EXPECT_EQ(m.obs_dim, want.obs_dim);
  EXPECT_EQ(m.context_dim, want.context_dim);
  EXPECT_EQ(m.goal_dim, want.goal_dim);
  EXPECT_EQ(m.action_dim, want.action_dim);
  EXPECT_GE(m.num_steps, 1);
  const auto n = static_cast<size_t>(m.num_steps);
  EXPECT_EQ(m.obs.size(), n * static_cast<size_t>(want.obs_dim));
  EXPECT_EQ(m.goal.size(), n * static_cast<size_t>(want.goal_dim));
  EXPECT_EQ(m.done.size(), n);
  EXPECT_EQ(m.info.size(), n * m.info_names.size());
  for (const auto* flags : {&m.done, &m.truncated, &m.period_start, &m.subgoal_tested}) {
    for (const int8_t f : *flags) EXPECT_TRUE(f == 0 || f == 1);
  }
}
void ExpectSaneAccepted(const WeightsFragment& m) {
  EXPECT_LT(m.fragment_index, m.fragment_count);
  EXPECT_GE(m.fragment_index, 0);
  EXPECT_LE(m.payload.size(), static_cast<size_t>(kMaxFragmentPayload));
  EXPECT_LE(static_cast<int64_t>(m.payload.size()), m.total_bytes);
  EXPECT_EQ(m.net_names.size(), m.net_params.size());
}
void ExpectSaneAccepted(const EpisodeSummary& m) { EXPECT_EQ(m.info.size(), m.info_names.size()); }
void ExpectSaneAccepted(const Metrics& m) { EXPECT_EQ(m.values.size(), m.names.size()); }
void ExpectSaneAccepted(const Heartbeat& m) { EXPECT_GE(m.rss_mb, 0.0); }
void ExpectSaneAccepted(const Control& m) {
  EXPECT_EQ(m.credit_steps.size(), m.actor_ids.size());
  EXPECT_GE(static_cast<int>(m.command), 0);
  EXPECT_LE(static_cast<int>(m.command), 2);
}
void ExpectSaneAccepted(const IngestRecord& m) {
  EXPECT_EQ(m.seqs.size(), m.actor_ids.size());
  EXPECT_GE(m.updates_after, m.updates_before);
}
void ExpectSaneAccepted(const ConfigMessage&) {}

/// Applies `mutation` to a copy of a valid encoding; returns false when the type has no field the
/// mutation can target.
bool Mutate(Mutation mutation, const std::vector<uint8_t>& valid,
            const std::vector<WireField>& layout, Rng& rng, std::vector<uint8_t>* out) {
  *out = valid;
  std::vector<const WireField*> pool;
  auto pick = [&](auto&& pred) -> const WireField* {
    pool.clear();
    for (const WireField& f : layout) {
      if (pred(f)) pool.push_back(&f);
    }
    return pool.empty() ? nullptr : pool[rng.Below(pool.size())];
  };
  auto random_at_least = [&](size_t lo) { return lo + rng.Below(out->size() - lo); };
  switch (mutation) {
    case Mutation::kFingerprintFlip:
      (*out)[rng.Below(8)] ^= static_cast<uint8_t>(1u << rng.Below(8));
      return true;
    case Mutation::kBitFlip: {
      const int flips = 1 + static_cast<int>(rng.Below(3));
      for (int i = 0; i < flips; ++i) {
        (*out)[random_at_least(8)] ^= static_cast<uint8_t>(1u << rng.Below(8));
      }
      return true;
    }
    case Mutation::kByteSet:
      (*out)[random_at_least(8)] = static_cast<uint8_t>(rng.Below(256));
      return true;
    case Mutation::kSignFlip: {
      const WireField* f = pick([](const WireField& f) {
        return (f.kind == WireKind::kInt32 || f.kind == WireKind::kInt64) &&
               f.size == f.element_size;
      });
      if (f == nullptr) return false;
      (*out)[f->offset] ^= 0x80;
      return true;
    }
    case Mutation::kCountNegative:
    case Mutation::kCountHuge: {
      const WireField* f = pick([](const WireField& f) { return IsCountLike(f.kind); });
      if (f == nullptr) return false;
      int32_t value = 0;
      if (mutation == Mutation::kCountNegative) {
        const int32_t choices[] = {-1, std::numeric_limits<int32_t>::min(),
                                   -1 - static_cast<int32_t>(rng.Below(1u << 30))};
        value = choices[rng.Below(3)];
      } else {
        // every limit is at most 2^20 + 1
        const int32_t choices[] = {std::numeric_limits<int32_t>::max(), 1 << 30,
                                   (1 << 21) + static_cast<int32_t>(rng.Below(1u << 30))};
        value = choices[rng.Below(3)];
      }
      WriteBig(*out, f->offset, static_cast<uint32_t>(value), 4);
      return true;
    }
    case Mutation::kCountOffByOne:
    case Mutation::kDimensionOffByOne: {
      const bool dims = mutation == Mutation::kDimensionOffByOne;
      const WireField* f = pick([dims](const WireField& f) {
        return dims ? f.kind == WireKind::kDimension
                    : (f.kind == WireKind::kCount || f.kind == WireKind::kStringLength);
      });
      if (f == nullptr) return false;
      const auto value = static_cast<int32_t>(ReadBig32(valid, f->offset));
      const int32_t changed = (value == 0 || rng.Below(2) == 0) ? value + 1 : value - 1;
      WriteBig(*out, f->offset, static_cast<uint32_t>(changed), 4);
      return true;
    }
    case Mutation::kTruncate: {
      const WireField& f = layout[rng.Below(layout.size())];
      const size_t positions[] = {f.offset, f.offset + (f.size > 1 ? 1 : 0), f.offset + f.size - 1,
                                  rng.Below(valid.size())};
      out->resize(positions[rng.Below(4)]);
      return true;
    }
    case Mutation::kAppend: {
      const size_t extra = 1 + rng.Below(32);
      for (size_t i = 0; i < extra; ++i) out->push_back(static_cast<uint8_t>(rng.Below(256)));
      return true;
    }
    case Mutation::kNonFinite: {
      const WireField* f = pick([](const WireField& f) {
        return f.kind == WireKind::kFloat32 || f.kind == WireKind::kFloat64;
      });
      if (f == nullptr) return false;
      const size_t at = f->offset + f->element_size * rng.Below(f->size / f->element_size);
      const int which = static_cast<int>(rng.Below(3));
      if (f->kind == WireKind::kFloat32) {
        const float v[] = {std::numeric_limits<float>::quiet_NaN(),
                           std::numeric_limits<float>::infinity(),
                           -std::numeric_limits<float>::infinity()};
        WriteBig(*out, at, std::bit_cast<uint32_t>(v[which]), 4);
      } else {
        const double v[] = {std::numeric_limits<double>::quiet_NaN(),
                            std::numeric_limits<double>::infinity(),
                            -std::numeric_limits<double>::infinity()};
        WriteBig(*out, at, std::bit_cast<uint64_t>(v[which]), 8);
      }
      return true;
    }
    case Mutation::kRunIdChar: {
      const WireField* f = pick([](const WireField& f) { return f.name == "run_id"; });
      if (f == nullptr || f->size < 2) return false;
      const size_t at = f->offset + rng.Below(f->size - 1);
      uint8_t c = (*out)[at];
      while (c == (*out)[at]) c = static_cast<uint8_t>('0' + rng.Below(75));
      (*out)[at] = c;
      return true;
    }
  }
  return false;
}

template <typename T>
class ValidationFuzzTest : public ::testing::Test {};

using AllTypes = ::testing::Types<TransitionChunk, WeightsFragment, EpisodeSummary, Metrics,
                                  Heartbeat, Control, IngestRecord, ConfigMessage>;
TYPED_TEST_SUITE(ValidationFuzzTest, AllTypes);

TYPED_TEST(ValidationFuzzTest, MutatedValidEncodingsNeverCrashAndAreRejectedForTheRightReason) {
  using T = TypeParam;
  constexpr int kMessages = 800;
  constexpr int kMutationsPerMessage = 12;
  const Expectations expect = TestExpectations();
  Rng rng(0xC4E2 + sizeof(T));
  std::array<Outcomes, kNumMutations> outcomes{};
  std::array<bool, kNumMutations> applicable{};
  int64_t decoded = 0;
  std::vector<uint8_t> bytes;

  for (int m = 0; m < kMessages; ++m) {
    const std::vector<uint8_t> valid = Encode(RandomMessage<T>(rng));
    const auto [layout, error] = DescribeWire<T>(valid);
    ASSERT_EQ(error, std::nullopt) << error->message;
    for (int k = 0; k < kMutationsPerMessage; ++k) {
      // draw until the mutation has a field to target in this type
      auto mutation = static_cast<Mutation>(rng.Below(kNumMutations));
      while (!Mutate(mutation, valid, layout, rng, &bytes)) {
        mutation = static_cast<Mutation>(rng.Below(kNumMutations));
      }
      applicable[static_cast<size_t>(mutation)] = true;
      std::optional<Decoded<T>> result;
      size_t largest = 0;
      try {
        AllocProbe probe;
        result.emplace(Decode<T>(bytes, expect));
        largest = probe.largest();
      } catch (const std::exception& e) {
        ADD_FAILURE() << "Decode threw on a " << kMutationNames[static_cast<int>(mutation)]
                      << " mutation: " << e.what();
        continue;
      }
      ++decoded;
      // nothing received may make the decoder allocate much more than the bytes received
      EXPECT_LE(largest, 2 * bytes.size() + 4096);
      Outcomes& slot = outcomes[static_cast<size_t>(mutation)];
      if (!result->ok()) {
        ++slot[static_cast<size_t>(result->error().reason)];
        EXPECT_FALSE(result->error().message.empty());
        continue;
      }
      ++slot[kAccepted];
      const T& msg = result->value();
      EXPECT_EQ(CheckMessage(msg, expect), std::nullopt);
      EXPECT_EQ(msg.run_id, kRunId);
      EXPECT_EQ(Encode(msg), bytes) << "an accepted message does not re-encode to its bytes";
      EXPECT_TRUE(AllFloatsFinite(bytes, DescribeWire<T>(bytes).first));
      ExpectSaneAccepted(msg);
    }
  }

  // print the outcome table: it is the evidence of what the fuzzing exercised
  std::cout << "fuzzed " << decoded << " mutated encodings\n";
  RejectCounts total;
  for (int i = 0; i < kNumMutations; ++i) {
    if (!applicable[static_cast<size_t>(i)]) continue;
    std::cout << "  " << kMutationNames[i] << ":";
    for (int r = 0; r < kNumRejectReasons; ++r) {
      total.by_reason[static_cast<size_t>(r)] += outcomes[static_cast<size_t>(i)][r];
      if (outcomes[static_cast<size_t>(i)][r] > 0) {
        std::cout << " " << RejectReasonName(static_cast<RejectReason>(r)) << "="
                  << outcomes[static_cast<size_t>(i)][r];
      }
    }
    std::cout << " accepted=" << outcomes[static_cast<size_t>(i)][kAccepted] << "\n";
  }
  std::cout << "  rejections: " << total.ToString() << "\n";

  EXPECT_EQ(decoded, kMessages * kMutationsPerMessage);
  auto all_rejected_as = [&](Mutation mutation, RejectReason reason) {
    const Outcomes& o = outcomes[static_cast<size_t>(mutation)];
    int64_t n = 0;
    for (const int64_t c : o) n += c;
    if (!applicable[static_cast<size_t>(mutation)]) return;
    EXPECT_GT(n, 0);
    EXPECT_EQ(o[static_cast<size_t>(reason)], n)
        << kMutationNames[static_cast<int>(mutation)] << " should always be "
        << RejectReasonName(reason);
  };
  all_rejected_as(Mutation::kFingerprintFlip, RejectReason::kFingerprint);
  all_rejected_as(Mutation::kCountNegative, RejectReason::kLength);
  all_rejected_as(Mutation::kCountHuge, RejectReason::kLength);
  all_rejected_as(Mutation::kDimensionOffByOne, RejectReason::kDimensions);
  all_rejected_as(Mutation::kTruncate, RejectReason::kTruncated);
  all_rejected_as(Mutation::kAppend, RejectReason::kLength);
  all_rejected_as(Mutation::kNonFinite, RejectReason::kNonFinite);
  all_rejected_as(Mutation::kRunIdChar, RejectReason::kForeignRun);

  // an off-by-one length misaligns what follows; a reparse that is fully self-consistent would
  // be a legitimate message, so only near-total rejection is demanded
  const Outcomes& off = outcomes[static_cast<size_t>(Mutation::kCountOffByOne)];
  int64_t off_total = 0;
  for (const int64_t c : off) off_total += c;
  EXPECT_GT(off_total, 0);
  EXPECT_GE(off_total - off[kAccepted], off_total * 95 / 100);

  // random damage must be neither always accepted nor always rejected
  for (const Mutation mixed : {Mutation::kBitFlip, Mutation::kByteSet}) {
    const Outcomes& o = outcomes[static_cast<size_t>(mixed)];
    int64_t rejected = 0;
    for (int r = 0; r < kNumRejectReasons; ++r) rejected += o[static_cast<size_t>(r)];
    EXPECT_GT(o[kAccepted], 0) << kMutationNames[static_cast<int>(mixed)];
    EXPECT_GT(rejected, 0) << kMutationNames[static_cast<int>(mixed)];
  }
  if constexpr (!std::is_same_v<T, ConfigMessage>) {
    EXPECT_GT(total.count(RejectReason::kRange), 0) << "no range check ever fired";
  }
}

TYPED_TEST(ValidationFuzzTest, EveryPrefixIsTruncated) {
  using T = TypeParam;
  Rng rng(77);
  for (int m = 0; m < 5; ++m) {
    const std::vector<uint8_t> valid = Encode(RandomMessage<T>(rng));
    for (size_t size = 0; size < valid.size(); ++size) {
      const Decoded<T> result =
          Decode<T>(std::span<const uint8_t>(valid.data(), size), TestExpectations());
      ASSERT_FALSE(result.ok()) << "a " << size << "-byte prefix of " << valid.size() << " passed";
      ASSERT_EQ(result.error().reason, RejectReason::kTruncated) << result.error().message;
    }
  }
}

}  // namespace
}  // namespace cher::transport
