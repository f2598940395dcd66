// Deterministic pseudo-random numbers: xoshiro256** seeded by SplitMix64, with our own
// uniform and normal transforms (std:: distributions differ between libraries, and the
// simulator's runs must be bit-identical for a given seed everywhere).
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

namespace ahead::rt {

constexpr uint64_t splitmix64(uint64_t& state) noexcept {
  uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Mixes a seed with a stream id, so independent streams (people, noise, sampling)
// come from one user seed.
constexpr uint64_t derive_seed(uint64_t seed, uint64_t stream) noexcept {
  uint64_t s = seed ^ (stream * 0xd1b54a32d192ed03ULL);
  return splitmix64(s);
}

class Rng {
 public:
  constexpr Rng() noexcept { reseed(1); }
  explicit constexpr Rng(uint64_t seed) noexcept { reseed(seed); }
  constexpr void reseed(uint64_t seed) noexcept {
    uint64_t sm = seed;
    for (uint64_t& word : s_) word = splitmix64(sm);
    has_spare_normal_ = false;
  }
  constexpr uint64_t next_u64() noexcept {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  // Uniform in [0, 1) with 53 random bits.
  constexpr double uniform() noexcept { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  constexpr double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n) (n > 0), without modulo bias worth caring about (n << 2^64).
  constexpr uint64_t below(uint64_t n) noexcept { return static_cast<uint64_t>(uniform() * static_cast<double>(n)); }
  // Standard normal by Box-Muller (both values used).
  double normal() noexcept {
    if (has_spare_normal_) {
      has_spare_normal_ = false;
      return spare_normal_;
    }
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_normal_ = r * std::sin(2.0 * std::numbers::pi * u2);
    has_spare_normal_ = true;
    return r * std::cos(2.0 * std::numbers::pi * u2);
  }
  double normal(double mean, double stddev) noexcept { return mean + stddev * normal(); }

 private:
  static constexpr uint64_t rotl(uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4]{};
  double spare_normal_ = 0.0;
  bool has_spare_normal_ = false;
};

}  // namespace ahead::rt
