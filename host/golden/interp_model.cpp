#include "golden/interp_model.h"

#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "golden/fixed_point.h"

namespace amb::golden {
namespace {

constexpr int64_t kOne = int64_t{1} << kInterpFracBits;
constexpr int kOffsetBits = 17;

int bits_for(int n) {  // ceil(log2(n)), >= 1: the HDL's $clog2
  int bits = 1;
  while ((int64_t{1} << bits) < n) ++bits;
  return bits;
}

int64_t mask(int64_t value, int bits) { return value & ((int64_t{1} << bits) - 1); }

// The 18-bit word of an entry as the HDL's signed RAM output.
int64_t entry(const std::vector<int64_t>& ram, int64_t addr) {
  return fx::sign_extend(static_cast<uint64_t>(ram.at(static_cast<size_t>(addr))), kInterpEntryBits);
}

std::array<InterpAxis, 2> read_geometry(const std::string& dir) {
  const auto words = read_memh(dir + "/geometry.memh", fx::kVariableBits, kInterpGeometryWords);
  std::array<InterpAxis, 2> axes;
  for (int a = 0; a < 2; ++a) {
    axes[a].base = words[4 * a];
    // scale, limit, edge: 17-bit fields of the 24-bit words, as the HDL takes them
    axes[a].scale = mask(words[4 * a + 1], kOffsetBits);
    axes[a].limit = mask(words[4 * a + 2], kOffsetBits);
    axes[a].edge = mask(words[4 * a + 3], kOffsetBits);
  }
  return axes;
}

void check_depth(const std::vector<int64_t>& ram, int depth, const char* what) {
  if (static_cast<int>(ram.size()) != depth) {
    throw std::invalid_argument(std::string(what) + ": " + std::to_string(ram.size()) +
                                " words, the HDL RAM has " + std::to_string(depth));
  }
}

}  // namespace

InterpCoordinate map_axis(int64_t value, const InterpAxis& axis, int coord_bits) {
  InterpCoordinate c;
  const int64_t offset = (value - axis.base) >> kInterpOffsetShift;  // arithmetic: floor
  c.clamped = offset < 0 || offset > axis.edge;
  const int64_t clamped = offset < 0 ? 0 : (offset > axis.limit ? axis.limit : offset);
  const int64_t coord = mask((clamped * axis.scale) >> kInterpScaleFrac, coord_bits);
  c.index = coord >> kInterpFracBits;
  c.fraction = coord & (kOne - 1);
  return c;
}

int64_t limit_current(int64_t value, bool* limited) {
  *limited = value > kInterpCurrentLimit || value < -kInterpCurrentLimit;
  if (value > kInterpCurrentLimit) return kInterpCurrentLimit;
  if (value < -kInterpCurrentLimit) return -kInterpCurrentLimit;
  return value;
}

std::vector<int64_t> read_memh(const std::string& path, int bits, size_t depth) {
  std::ifstream in(path);
  if (!in) {
    throw std::runtime_error(path + ": cannot open the table image (run `python -m gen build --out build/model`)");
  }
  std::vector<int64_t> words;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto comment = line.find("//");
    if (comment != std::string::npos) line.resize(comment);
    std::istringstream text(line);
    std::string token, extra;
    if (!(text >> token)) continue;
    size_t used = 0;
    uint64_t word = 0;
    // hex digits only, one word a line (stoull alone would take "0x1f", "+1f" and ignore a 2nd word)
    if (token.find_first_not_of("0123456789abcdefABCDEF") == std::string::npos && !(text >> extra)) {
      try {
        word = std::stoull(token, &used, 16);
      } catch (const std::exception&) {
        used = 0;
      }
    }
    if (used != token.size() || (bits < 64 && (word >> bits) != 0)) {
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": '" + line +
                               "' is not a " + std::to_string(bits) + "-bit hex word");
    }
    words.push_back(fx::sign_extend(word, bits));
  }
  if (words.size() != depth) {
    throw std::runtime_error(path + ": " + std::to_string(words.size()) + " words, expected " +
                             std::to_string(depth) + " (regenerate the tables)");
  }
  return words;
}

void write_memh(const std::string& path, const std::vector<int64_t>& words, int bits) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot write");
  const int digits = (bits + 3) / 4;
  char buf[32];
  for (const int64_t w : words) {
    if (w < fx::min_of(bits) || w > static_cast<int64_t>((uint64_t{1} << bits) - 1)) {
      throw std::invalid_argument(path + ": word " + std::to_string(w) + " does not fit " +
                                  std::to_string(bits) + " bits");
    }
    std::snprintf(buf, sizeof buf, "%0*" PRIx64 "\n", digits, fx::to_word(w, bits));
    out << buf;
  }
}

// ------------------------------------------------------------------------- sum of areas
BilinearModel::BilinearModel(InterpAxis position, InterpAxis force, std::vector<int64_t> rows_even,
                             std::vector<int64_t> rows_odd, int x_breaks, int f_breaks)
    : position_(position), force_(force), rows_even_(std::move(rows_even)),
      rows_odd_(std::move(rows_odd)), row_bits_(bits_for(x_breaks)), col_bits_(bits_for(f_breaks)),
      depth_(1 << (row_bits_ - 1 + col_bits_)) {
  check_depth(rows_even_, depth_, "rows_even");
  check_depth(rows_odd_, depth_, "rows_odd");
}

BilinearModel BilinearModel::load(const std::string& dir, int x_breaks, int f_breaks) {
  const auto axes = read_geometry(dir);
  const size_t depth = size_t{1} << (bits_for(x_breaks) - 1 + bits_for(f_breaks));
  return BilinearModel(axes[0], axes[1], read_memh(dir + "/rows_even.memh", kInterpEntryBits, depth),
                       read_memh(dir + "/rows_odd.memh", kInterpEntryBits, depth), x_breaks, f_breaks);
}

InterpResult BilinearModel::evaluate(int64_t position, int64_t force) const {
  const InterpCoordinate x = map_axis(position, position_, row_bits_ + kInterpFracBits);
  const InterpCoordinate f = map_axis(force, force_, col_bits_ + kInterpFracBits);
  const bool odd = x.index & 1;
  const int64_t x_frac_c = kOne - x.fraction;
  const int64_t x_odd = odd ? x_frac_c : x.fraction;  // weight of the odd row
  const int64_t x_even = odd ? x.fraction : x_frac_c;
  const int64_t y = f.fraction;
  const int64_t even_half = mask((x.index >> 1) + (odd ? 1 : 0), row_bits_ - 1);  // (ix + 1) / 2
  const int64_t odd_half = x.index >> 1;
  const int64_t col_lo = f.index, col_hi = mask(f.index + 1, col_bits_);
  const int64_t e_lo = entry(rows_even_, (even_half << col_bits_) | col_lo);
  const int64_t e_hi = entry(rows_even_, (even_half << col_bits_) | col_hi);
  const int64_t o_lo = entry(rows_odd_, (odd_half << col_bits_) | col_lo);
  const int64_t o_hi = entry(rows_odd_, (odd_half << col_bits_) | col_hi);
  // areas (A11 = x_frac y_frac of the paper is the one of the corner diagonal to the origin)
  const int64_t a_o_hi = fx::round_shift(x_odd * y, kInterpFracBits);
  const int64_t a_o_lo = x_odd - a_o_hi;
  const int64_t a_e_hi = y - a_o_hi;
  const int64_t a_e_lo = (x_even - y) + a_o_hi;
  const int64_t sum = a_e_lo * e_lo + a_e_hi * e_hi + a_o_lo * o_lo + a_o_hi * o_hi;
  InterpResult r;
  r.current = limit_current(fx::round_shift(sum, 2 * kInterpFracBits - fx::kFractionBits), &r.saturated);
  r.clamped = x.clamped || f.clamped;
  return r;
}

// ------------------------------------------------------------------------- 2nd-order surfaces
QuadraticModel::QuadraticModel(InterpAxis position, InterpAxis force,
                               std::array<std::vector<int64_t>, 5> coeffs, int x_pieces, int f_pieces)
    : position_(position), force_(force), coeffs_(std::move(coeffs)), x_bits_(bits_for(x_pieces)),
      f_bits_(bits_for(f_pieces)), depth_(1 << (x_bits_ + f_bits_)) {
  for (const auto& c : coeffs_) check_depth(c, depth_, "coefficient RAM");
}

QuadraticModel QuadraticModel::load(const std::string& dir, int x_pieces, int f_pieces) {
  const auto axes = read_geometry(dir);
  const size_t depth = size_t{1} << (bits_for(x_pieces) + bits_for(f_pieces));
  std::array<std::vector<int64_t>, 5> coeffs;
  for (int k = 0; k < 5; ++k) {
    coeffs[k] = read_memh(dir + "/c" + std::to_string(k) + ".memh", kInterpEntryBits, depth);
  }
  return QuadraticModel(axes[0], axes[1], std::move(coeffs), x_pieces, f_pieces);
}

InterpResult QuadraticModel::evaluate(int64_t position, int64_t force) const {
  const InterpCoordinate x = map_axis(position, position_, x_bits_ + kInterpFracBits);
  const InterpCoordinate f = map_axis(force, force_, f_bits_ + kInterpFracBits);
  const int64_t addr = (mask(x.index, x_bits_) << f_bits_) | mask(f.index, f_bits_);
  int64_t c[5];
  for (int k = 0; k < 5; ++k) c[k] = entry(coeffs_[k], addr);
  const int64_t u = x.fraction, v = f.fraction;
  const int64_t half = kOne / 2;
  const int64_t t1 = fx::saturate((c[1] * kOne + half + c[3] * v) >> kInterpFracBits, kInterpEntryBits);
  const int64_t acc = c[0] * kOne + (int64_t{1} << 9) + u * t1;
  const int64_t t2 = fx::saturate((c[2] * kOne + half + c[4] * v) >> kInterpFracBits, kInterpEntryBits);
  InterpResult r;
  r.current = limit_current((acc + v * t2) >> (2 * kInterpFracBits - fx::kFractionBits), &r.saturated);
  r.clamped = x.clamped || f.clamped;
  return r;
}

}  // namespace amb::golden
