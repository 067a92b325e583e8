#pragma once
// A small, fully specified pseudo-random number generator, so that noise,
// surface sampling and every seeded operation produce the same numbers on every
// platform and compiler. std::normal_distribution (and the other standard
// distributions) are implementation-defined and differ between libstdc++, libc++
// and MSVC; fairmesh never uses them.
//
// Engine: xoshiro256** (Blackman & Vigna), state seeded with splitmix64.
// uniform(): the top 53 bits of one draw, exact in IEEE double.
// normal(): Marsaglia's polar method with an in-library logarithm built from
// +, -, *, / and sqrt only (all correctly rounded in IEEE-754), compiled without
// floating-point contraction, so the deviates are bit-identical everywhere
// IEEE-754 double arithmetic is used (any x86-64 or ARM64 compiler).

#include <cstdint>

namespace fairmesh {

class Random {
 public:
  /// Seeds the generator from `seed`; `stream` selects an independent sequence
  /// for the same seed (e.g. one stream per mesh of a scene).
  explicit Random(std::uint64_t seed = 1, std::uint64_t stream = 0);

  /// Next raw 64-bit value.
  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  /// Uniform double in [0, 1), a multiple of 2^-53.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

  /// Uniform double in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

  /// Uniform integer in [0, n) (n > 0), without modulo bias.
  std::uint64_t below(std::uint64_t n);

  /// Standard normal deviate (mean 0, standard deviation 1).
  double normal();

  /// Normal deviate with the given mean and standard deviation.
  double normal(double mean, double sigma) { return mean + sigma * normal(); }

  /// splitmix64 step: advances `state` and returns a well-mixed 64-bit value.
  static std::uint64_t splitmix64(std::uint64_t& state);

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

/// Natural logarithm of a positive finite x using only IEEE-754 basic operations
/// (bit-reproducible; |relative error| < 2e-16). Used by Random::normal().
double reproducible_log(double x);

}  // namespace fairmesh
