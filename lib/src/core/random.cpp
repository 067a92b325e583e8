// Compiled with -ffp-contract=off (see lib/CMakeLists.txt): no fused multiply-add
// may change the rounding of the deviates between compilers or targets.
#include "fairmesh/core/random.hpp"

#include <cmath>
#include <limits>

namespace fairmesh {

std::uint64_t Random::splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

Random::Random(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t sm = seed;
  // Mix the stream in through a second splitmix chain so that (seed, stream)
  // pairs never alias (seed + 1, stream - 1).
  std::uint64_t st = stream ^ 0x6A09E667F3BCC909ull;
  const std::uint64_t stream_key = splitmix64(st);
  sm ^= stream_key;
  for (auto& s : s_) s = splitmix64(sm);
  // xoshiro's all-zero state is a fixed point; splitmix64 never yields four
  // zeros in a row, but keep the guarantee explicit.
  if ((s_[0] | s_[1] | s_[2] | s_[3]) == 0) s_[0] = 1;
}

std::uint64_t Random::below(std::uint64_t n) {
  if (n == 0) return 0;
  // Rejection of the lowest (2^64 mod n) values makes x mod n exactly uniform
  // (portable: no 128-bit multiply).
  const std::uint64_t threshold = (0 - n) % n;
  for (;;) {
    const std::uint64_t x = next();
    if (x >= threshold) return x % n;
  }
}

double reproducible_log(double x) {
  if (!(x > 0.0))
    return x == 0.0 ? -std::numeric_limits<double>::infinity()
                    : std::numeric_limits<double>::quiet_NaN();
  if (!std::isfinite(x)) return x;
  int e = 0;
  double m = std::frexp(x, &e);  // exact: x = m * 2^e, m in [0.5, 1)
  constexpr double sqrt_half = 0.70710678118654752440;
  if (m < sqrt_half) {
    m *= 2.0;  // exact
    --e;
  }
  // m in [sqrt(1/2), sqrt(2)): log(m) = 2 atanh(s), s = (m-1)/(m+1), |s| < 0.1716.
  // m - 1 is exact (Sterbenz). The odd series sum_k s^(2k+1)/(2k+1) converges to
  // double precision after 12 terms (s^2 < 0.0295, 0.0295^12 < 1e-18).
  const double s = (m - 1.0) / (m + 1.0);
  const double s2 = s * s;
  double poly = 1.0 / 25.0;
  for (int k = 11; k >= 0; --k) poly = poly * s2 + 1.0 / static_cast<double>(2 * k + 1);
  // ln 2 split so that e * ln2_hi is exact for |e| < 2^11.
  constexpr double ln2_hi = 6.93147180369123816490e-01;
  constexpr double ln2_lo = 1.90821492927058770002e-10;
  const double de = static_cast<double>(e);
  return de * ln2_hi + (de * ln2_lo + 2.0 * s * poly);
}

double Random::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  for (;;) {
    const double u = 2.0 * uniform() - 1.0;
    const double v = 2.0 * uniform() - 1.0;
    const double s = u * u + v * v;
    if (s >= 1.0 || s == 0.0) continue;
    const double f = std::sqrt(-2.0 * reproducible_log(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }
}

}  // namespace fairmesh
