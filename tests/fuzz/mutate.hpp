#pragma once
// A small deterministic mutator (no libFuzzer needed): bit flips, byte sets,
// "interesting" integers written over 1/2/4/8 bytes, truncation, block
// duplication and deletion, and ASCII number replacement for text formats.
// The test suite runs a fixed number of mutations of every seed through the
// fuzz target bodies, so the same inputs are tried on every run and with every
// compiler; scripts/fuzz.sh runs libFuzzer for coverage-guided long runs.

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <random>
#include <string>

namespace fairmesh::fuzz {

class Mutator {
 public:
  explicit Mutator(std::uint64_t seed) : rng_(seed) {}

  /// `input` changed by 1 to 4 random edits.
  std::string mutate(std::string input) {
    const int edits = 1 + static_cast<int>(next(4));
    for (int e = 0; e < edits; ++e) edit(input);
    return input;
  }

 private:
  std::mt19937_64 rng_;

  std::uint64_t next(std::uint64_t n) { return n == 0 ? 0 : rng_() % n; }

  void edit(std::string& s) {
    switch (next(8)) {
      case 0:  // flip one bit
        if (!s.empty()) s[next(s.size())] ^= static_cast<char>(1u << next(8));
        break;
      case 1:  // set one byte
        if (!s.empty()) s[next(s.size())] = static_cast<char>(next(256));
        break;
      case 2: {  // an interesting integer over 1, 2, 4 or 8 bytes
        static constexpr std::uint64_t values[] = {0,          1,          0x7f,       0x80,
                                                   0xff,       0x7fff,     0xffff,     0x7fffffff,
                                                   0x80000000, 0xffffffff, ~0ull >> 1, ~0ull};
        const std::size_t width = std::size_t{1} << next(4);
        if (s.size() < width) break;
        const std::uint64_t v = values[next(std::size(values))];
        std::memcpy(s.data() + next(s.size() - width + 1), &v, width);  // little endian
        break;
      }
      case 3:  // truncate
        s.resize(next(s.size() + 1));
        break;
      case 4: {  // duplicate a block
        if (s.empty()) break;
        const std::size_t at = next(s.size());
        const std::size_t len = 1 + next(std::min<std::size_t>(64, s.size() - at));
        s.insert(next(s.size() + 1), s.substr(at, len));
        break;
      }
      case 5: {  // delete a block
        if (s.empty()) break;
        const std::size_t at = next(s.size());
        s.erase(at, 1 + next(std::min<std::size_t>(64, s.size() - at)));
        break;
      }
      default: {  // replace a decimal number (text formats, JSON) by an extreme one
        static const char* numbers[] = {
            "-1",    "0",   "4294967295",           "4294967296",
            "1e308", "nan", "-9223372036854775808", "99999999999999999999",
            "1.5",   "inf"};
        const std::size_t start = next(s.size() + 1);
        std::size_t a = start;
        while (a < s.size() && !(s[a] >= '0' && s[a] <= '9')) ++a;
        if (a >= s.size()) break;
        std::size_t b = a;
        while (b < s.size() && ((s[b] >= '0' && s[b] <= '9') || s[b] == '.')) ++b;
        s.replace(a, b - a, numbers[next(std::size(numbers))]);
        break;
      }
    }
  }
};

}  // namespace fairmesh::fuzz
