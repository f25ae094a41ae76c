// Fixed-point arithmetic shared by the golden models and the HDL (docs/architecture.md, "Time base" and "Number formats").
// Variables are 24-bit signed, coefficients 28-bit signed, both with 22 fractional bits (Table IV).
// Rounding on write-back is round-half-up: (acc + 2^(s-1)) >> s, arithmetic shift, the same as the
// HDL's `>>>` after adding the half LSB; then saturation to the destination width.
#pragma once
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "amb_contract.h"  // config/hardware.toml

namespace amb::fx {

constexpr int kVariableBits = contract::kVariableBits;        // variables, Table IV (24)
constexpr int kCoefficientBits = contract::kCoefficientBits;  // model coefficients, Table IV (28)
constexpr int kFractionBits = contract::kFractionBits;        // fraction of both, Table IV (22)

constexpr int64_t max_of(int bits) { return (int64_t{1} << (bits - 1)) - 1; }
constexpr int64_t min_of(int bits) { return -(int64_t{1} << (bits - 1)); }

// Two's-complement word of `bits` bits (as stored in a .memh or a port) to a signed value.
constexpr int64_t sign_extend(uint64_t word, int bits) {
  const uint64_t mask = (bits == 64) ? ~uint64_t{0} : ((uint64_t{1} << bits) - 1);
  word &= mask;
  const uint64_t sign = uint64_t{1} << (bits - 1);
  return static_cast<int64_t>((word ^ sign) - sign);
}

// Signed value to its `bits`-bit two's-complement word.
constexpr uint64_t to_word(int64_t value, int bits) {
  const uint64_t mask = (bits == 64) ? ~uint64_t{0} : ((uint64_t{1} << bits) - 1);
  return static_cast<uint64_t>(value) & mask;
}

// Clamp to the range of a signed `bits`-bit number; *saturated is set when it clamped.
constexpr int64_t saturate(int64_t value, int bits, bool* saturated = nullptr) {
  const int64_t hi = max_of(bits), lo = min_of(bits);
  if (value > hi) { if (saturated) *saturated = true; return hi; }
  if (value < lo) { if (saturated) *saturated = true; return lo; }
  if (saturated) *saturated = false;
  return value;
}

// Round half up and shift right by `shift` bits (shift >= 1).
constexpr int64_t round_shift(int64_t value, int shift) {
  return (value + (int64_t{1} << (shift - 1))) >> shift;
}

inline double to_double(int64_t value, int frac = kFractionBits) {
  return std::ldexp(static_cast<double>(value), -frac);
}

// Nearest representable value (ties away from zero), saturated to `bits`.
inline int64_t from_double(double x, int bits, int frac = kFractionBits, bool* saturated = nullptr) {
  const double scaled = std::round(std::ldexp(x, frac));
  if (std::isnan(scaled)) { if (saturated) *saturated = true; return 0; }
  if (scaled >= static_cast<double>(max_of(bits))) { if (saturated) *saturated = scaled > max_of(bits); return max_of(bits); }
  if (scaled <= static_cast<double>(min_of(bits))) { if (saturated) *saturated = scaled < min_of(bits); return min_of(bits); }
  if (saturated) *saturated = false;
  return static_cast<int64_t>(scaled);
}

// ---- per-unit values and Q1.22 variable words (ADC words, references, DAC words, states)
// One LSB of a variable word in per-unit: 2^-22 pu.
inline constexpr double kLsbPu = 1.0 / static_cast<double>(int64_t{1} << kFractionBits);

// The per-unit value of a variable word.
inline double pu_of_word(int64_t word) { return static_cast<double>(word) * kLsbPu; }

// The nearest variable word of a per-unit value (ties away from zero). Outside the word's range
// [-2, 2) it throws std::out_of_range "<who>: <pu> pu is outside the 24-bit Q1.22 range [-2, 2)":
// a value is never silently clipped.
inline int64_t word_of_pu(double pu, const char* who) {
  const double scaled = std::round(pu / kLsbPu);
  if (!(scaled >= static_cast<double>(min_of(kVariableBits)) && scaled <= static_cast<double>(max_of(kVariableBits))))
    throw std::out_of_range(std::string(who) + ": " + std::to_string(pu) + " pu is outside the " +
                            std::to_string(kVariableBits) + "-bit Q1." + std::to_string(kFractionBits) +
                            " range [-2, 2)");
  return static_cast<int64_t>(scaled);
}

}  // namespace amb::fx
