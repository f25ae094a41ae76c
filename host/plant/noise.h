// Seeded Gaussian noise: std::mt19937_64 and our own Box-Muller transform, so the sequence is
// fixed by the seed alone (std::normal_distribution's algorithm differs between standard libraries).
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace amb::plant {

// SplitMix64 finaliser: derives independent stream seeds from one run seed.
constexpr uint64_t mix_seed(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

class NormalSource {
 public:
  explicit NormalSource(uint64_t seed = 0) { reseed(seed); }

  void reseed(uint64_t seed) {
    engine_.seed(seed);
    has_spare_ = false;
    spare_ = 0.0;
  }

  // One standard normal deviate (mean 0, variance 1).
  double next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    constexpr double kTwoPi = 6.28318530717958647692;
    const double u1 = open_unit();
    const double u2 = open_unit();
    const double radius = std::sqrt(-2.0 * std::log(u1));
    spare_ = radius * std::sin(kTwoPi * u2);
    has_spare_ = true;
    return radius * std::cos(kTwoPi * u2);
  }

 private:
  // Uniform in (0, 1): the top 53 bits of one 64-bit draw, offset by half an LSB (never 0 or 1).
  double open_unit() { return (static_cast<double>(engine_() >> 11) + 0.5) * 0x1.0p-53; }

  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace amb::plant
