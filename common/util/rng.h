#pragma once
/// @file
/// A small, fast, seedable random generator whose whole state can be saved and restored, so a
/// checkpointed learner or actor continues bit-identically.

#include <array>
#include <cstdint>

namespace cher {

/// xoshiro256++ with SplitMix64 seeding, plus the few distributions cher needs. Unlike the
/// standard library's distributions, the results are the same on every platform and compiler.
class Rng {
 public:
  /// The full generator state: four words of xoshiro state and a cached normal deviate.
  struct State {
    std::array<uint64_t, 4> words{};
    double cached_normal = 0.0;
    bool has_cached_normal = false;
  };

  /// Seeds from one 64-bit value.
  explicit Rng(uint64_t seed = 0) { Seed(seed); }

  /// Seeds from a (run seed, stream) pair, e.g. (run seed, actor id): distinct streams never
  /// share a sequence.
  Rng(uint64_t seed, uint64_t stream) { Seed(seed ^ Mix(stream + 0x9E3779B97F4A7C15ULL)); }

  /// Re-seeds from one 64-bit value.
  void Seed(uint64_t seed);

  /// The next raw 64-bit value.
  uint64_t NextU64();

  /// Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(NextU64() >> 11) * 0x1.0p-53; }

  /// Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }

  /// Standard normal deviate (Marsaglia polar method; the second deviate is cached).
  double Normal();

  /// Normal with the given mean and standard deviation.
  double Normal(double mean, double stddev) { return mean + stddev * Normal(); }

  /// Uniform integer in [0, n); @pre n > 0.
  uint64_t Below(uint64_t n);

  /// The state, for checkpoints.
  const State& state() const { return state_; }

  /// Restores a state saved with state().
  void set_state(const State& state) { state_ = state; }

  /// SplitMix64 finaliser: a good 64-bit mixing function, also used to derive seeds.
  static uint64_t Mix(uint64_t x);

 private:
  State state_;
};

}  // namespace cher
