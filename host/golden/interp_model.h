// Bit-exact golden models of the two force-field interpolators (section VI-A, Table III):
// hdl/interp_bilinear.sv (sum of areas) and hdl/interp_quadratic.sv (2nd-order surfaces).
//
// Every step is the HDL's integer arithmetic (see the headers of those files and of
// gen/interp_tables.py, which writes the tables both read):
//   axis        offset = (v - base) >> 7, clamped to [0, limit], clamped flag = offset < 0 or
//               offset > edge; coordinate = (offset * scale) >> 10 = index * 2^16 + fraction
//   bilinear    areas of the odd/even row and the low/high column, A_o,hi = round(x_o y / 2^16)
//               (round half up), sum of area x entry, (sum + 2^9) >> 10
//   quadratic   t1 = sat18((c1 2^16 + c3 v + 2^15) >> 16), acc = c0 2^16 + 2^9 + u t1,
//               t2 = sat18((c2 2^16 + c4 v + 2^15) >> 16), i_c = (acc + v t2) >> 10
//   output      limited to +-1 pu (Q1.22: +-2^22), flagged as saturated
// Values are signed integers of the fixed-point words: ports Q1.22 (24-bit), entries Q2.16.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace amb::golden {

constexpr int kInterpOffsetShift = 7;   // Q1.22 -> offset in 2^-15 pu
constexpr int kInterpScaleFrac = 10;    // fractional bits of an axis scale
constexpr int kInterpFracBits = 16;     // fraction of a cell coordinate (x_frac, u, ...)
constexpr int kInterpEntryBits = 18;    // table entries and coefficients, Q2.16
constexpr int64_t kInterpCurrentLimit = int64_t{1} << 22;  // 1 pu in Q1.22
constexpr int kInterpGeometryWords = 8;

// One table axis: the four words of geometry.memh (gen/interp_tables.py AxisGeometry).
struct InterpAxis {
  int64_t base = 0;   // first breakpoint - 2^6, Q1.22
  int64_t scale = 0;  // cells per offset step, 10 fractional bits (17 bits)
  int64_t limit = 0;  // largest offset used (17 bits)
  int64_t edge = 0;   // offset of the last breakpoint (17 bits)
};

struct InterpCoordinate {
  int64_t index = 0;     // cell / piece
  int64_t fraction = 0;  // 16-bit fraction in the cell
  bool clamped = false;  // the value lay outside the table range
};

// `value` is a Q1.22 word's signed value; `coord_bits` the HDL's coordinate register width.
InterpCoordinate map_axis(int64_t value, const InterpAxis& axis, int coord_bits);

// Limit to +-1 pu; *limited says whether it did.
int64_t limit_current(int64_t value, bool* limited);

struct InterpResult {
  int64_t current = 0;     // Q1.22
  bool clamped = false;    // position or force outside the table range
  bool saturated = false;  // the current was limited to +-1 pu
};

// A .memh image (one hex word a line, `bits` wide) as signed values; exactly `depth` words.
// Throws std::runtime_error naming the file and line on a missing file or a bad word.
std::vector<int64_t> read_memh(const std::string& path, int bits, size_t depth);
// Writes signed values as a .memh image (for tests that build tables of their own).
void write_memh(const std::string& path, const std::vector<int64_t>& words, int bits);

// Sum of areas (interp_bilinear): rows of even position index in rows_even, odd in rows_odd,
// address = row / 2 * 2^col_bits + column.
class BilinearModel {
 public:
  BilinearModel(InterpAxis position, InterpAxis force, std::vector<int64_t> rows_even,
                std::vector<int64_t> rows_odd, int x_breaks = 30, int f_breaks = 50);
  // Reads DIR/{geometry,rows_even,rows_odd}.memh.
  static BilinearModel load(const std::string& dir, int x_breaks = 30, int f_breaks = 50);

  InterpResult evaluate(int64_t position, int64_t force) const;

  const InterpAxis& position_axis() const { return position_; }
  const InterpAxis& force_axis() const { return force_; }
  int depth() const { return depth_; }

 private:
  InterpAxis position_, force_;
  std::vector<int64_t> rows_even_, rows_odd_;
  int row_bits_, col_bits_, depth_;
};

// Piecewise 2nd-order surfaces (interp_quadratic): c0..c4 at address ix * 2^f_bits + iy.
class QuadraticModel {
 public:
  QuadraticModel(InterpAxis position, InterpAxis force, std::array<std::vector<int64_t>, 5> coeffs,
                 int x_pieces = 30, int f_pieces = 30);
  // Reads DIR/{geometry,c0,c1,c2,c3,c4}.memh.
  static QuadraticModel load(const std::string& dir, int x_pieces = 30, int f_pieces = 30);

  InterpResult evaluate(int64_t position, int64_t force) const;

  const InterpAxis& position_axis() const { return position_; }
  const InterpAxis& force_axis() const { return force_; }
  int depth() const { return depth_; }

 private:
  InterpAxis position_, force_;
  std::array<std::vector<int64_t>, 5> coeffs_;
  int x_bits_, f_bits_, depth_;
};

}  // namespace amb::golden
