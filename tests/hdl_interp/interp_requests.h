// The interpolator test requests, one definition for the Verilated suite (test_interp.cpp) and the
// Icarus vectors (interp_vectors.cpp): the corner words of an axis and the seeded random requests.
#pragma once
#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include "golden/interp_model.h"

namespace amb::test {

inline constexpr int32_t kMaxWord = (1 << 23) - 1;
inline constexpr int32_t kMinWord = -(1 << 23);

// Words of one axis worth testing: its edges and breakpoints, one LSB and one offset step (2^7)
// either side, beyond both ends, zero, the extremes of the 24-bit port.
inline std::vector<int32_t> corner_words(const amb::golden::InterpAxis& axis, int cells) {
  const int64_t lo = axis.base + (1 << (amb::golden::kInterpOffsetShift - 1));
  const int64_t hi = lo + (axis.edge << amb::golden::kInterpOffsetShift);
  std::vector<int64_t> w = {0, 1, -1, kMaxWord, kMinWord, kMaxWord - 1, kMinWord + 1};
  for (int k = 0; k <= cells; ++k) {
    const int64_t b = lo + (hi - lo) * k / cells;
    for (int64_t d : {0, 1, -1, 63, 64, 65, -64, -65, 128, -128}) w.push_back(b + d);
  }
  for (int64_t d : {1 << 10, 1 << 16, 1 << 20}) {
    w.push_back(lo - d);
    w.push_back(hi + d);
  }
  std::vector<int32_t> out;
  for (int64_t v : w) {
    if (v >= kMinWord && v <= kMaxWord) out.push_back(static_cast<int32_t>(v));
  }
  return out;
}

// Mostly inside the table range (the operating case), a quarter anywhere in the 24-bit range.
// Request: any type with int32_t position, force and unsigned tag.
template <class Request>
std::vector<Request> random_requests(const amb::golden::InterpAxis& x, const amb::golden::InterpAxis& f, size_t n,
                                     uint64_t seed) {
  std::mt19937_64 rng(seed);
  const auto inside = [&](const amb::golden::InterpAxis& a) {
    const int64_t lo = a.base + 64, hi = lo + (a.edge << 7);
    return std::uniform_int_distribution<int64_t>(lo - 4096, hi + 4096);
  };
  auto x_in = inside(x), f_in = inside(f);
  std::uniform_int_distribution<int32_t> any(kMinWord, kMaxWord);
  std::uniform_int_distribution<int> pick(0, 3);
  std::vector<Request> out(n);
  for (size_t i = 0; i < n; ++i) {
    const bool wild = pick(rng) == 0;
    out[i].position = wild ? any(rng) : static_cast<int32_t>(std::clamp<int64_t>(x_in(rng), kMinWord, kMaxWord));
    out[i].force = wild ? any(rng) : static_cast<int32_t>(std::clamp<int64_t>(f_in(rng), kMinWord, kMaxWord));
    out[i].tag = static_cast<unsigned>(i % 8);
  }
  return out;
}

}  // namespace amb::test
