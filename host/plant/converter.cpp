#include "plant/converter.h"

#include <cmath>

#include "golden/fixed_point.h"
#include "plant/option_error.h"

namespace amb::plant {

Converter::Converter(const std::string& name, int bits, double range_pu) {
  if (bits < 2 || bits > 24) bad_option(name + "_bits", "must be in [2, 24], got " + std::to_string(bits));
  if (!(range_pu > 0.0 && range_pu < 2.0))
    bad_option(name + "_range_pu", "must be in (0, 2) pu, got " + option_value(range_pu));
  if (2.0 * range_pu / std::ldexp(1.0, bits) < std::ldexp(1.0, -fx::kFractionBits))
    bad_option(name + "_bits", "the LSB is finer than the Q22 word; use fewer bits or a wider range");
  lsb_pu_ = 2.0 * range_pu / std::ldexp(1.0, bits);
  code_max_ = (int64_t{1} << (bits - 1)) - 1;
}

int64_t Converter::code(double value_pu) const {
  const double code = std::floor(value_pu / lsb_pu_ + 0.5);
  if (!(code <= static_cast<double>(code_max_))) return std::isnan(code) ? 0 : code_max_;
  if (code < static_cast<double>(-code_max_ - 1)) return -code_max_ - 1;
  return static_cast<int64_t>(code);
}

}  // namespace amb::plant
