#include "common/util/rng.h"

#include <cmath>

#include "common/util/check.h"

namespace cher {
namespace {

uint64_t RotateLeft(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

uint64_t Rng::Mix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

void Rng::Seed(uint64_t seed) {
  // SplitMix64 fills the state, as the xoshiro authors recommend; it never yields all zeros.
  uint64_t x = seed;
  for (auto& word : state_.words) {
    word = Mix(x);
    x += 0x9E3779B97F4A7C15ULL;
  }
  state_.has_cached_normal = false;
  state_.cached_normal = 0.0;
}

uint64_t Rng::NextU64() {
  auto& s = state_.words;
  const uint64_t result = RotateLeft(s[0] + s[3], 23) + s[0];
  const uint64_t t = s[1] << 17;
  s[2] ^= s[0];
  s[3] ^= s[1];
  s[1] ^= s[2];
  s[0] ^= s[3];
  s[2] ^= t;
  s[3] = RotateLeft(s[3], 45);
  return result;
}

double Rng::Normal() {
  if (state_.has_cached_normal) {
    state_.has_cached_normal = false;
    return state_.cached_normal;
  }
  double u, v, s;
  do {
    u = Uniform(-1.0, 1.0);
    v = Uniform(-1.0, 1.0);
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double scale = std::sqrt(-2.0 * std::log(s) / s);
  state_.cached_normal = v * scale;
  state_.has_cached_normal = true;
  return u * scale;
}

uint64_t Rng::Below(uint64_t n) {
  CHER_THROW_UNLESS(n > 0, "Rng::Below needs a positive bound, got 0");
  // rejection sampling removes the modulo bias
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  uint64_t x;
  do {
    x = NextU64();
  } while (x >= limit);
  return x % n;
}

}  // namespace cher
