#pragma once

#include <cstdint>
#include <string>

namespace amb::plant {

// An ADC or DAC between a physical value in pu and its two's-complement code: `bits` bits over
// +-range_pu (LSB 2 range / 2^bits), nearest code with halves rounded up as the HDL rounds,
// clipped to the code range. The plant has one of each (PlantOptions adc_*, dac_*).
class Converter {
 public:
  Converter() = default;
  // `name` is the options' prefix ("adc", "dac"): a bad width or range throws
  // std::invalid_argument naming PlantOptions.<name>_bits or <name>_range_pu and the fix.
  Converter(const std::string& name, int bits, double range_pu);

  int64_t code(double value_pu) const;                      // NaN -> 0
  double value_pu(int64_t code) const { return static_cast<double>(code) * lsb_pu_; }
  double lsb_pu() const { return lsb_pu_; }
  int64_t code_max() const { return code_max_; }              // the code range: [-code_max() - 1, code_max()]

 private:
  double lsb_pu_ = 0.0;
  int64_t code_max_ = 0;
};

}  // namespace amb::plant
