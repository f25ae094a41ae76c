#include "bench/shadow.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "bench/float_loop.h"
#include "golden/fixed_point.h"

namespace amb::bench {

void FloatShadow::schedule_design(const DesignSwap& swap) {
  if (swap.to >= designs_.size() || !designs_[swap.to]) throw std::logic_error("FloatShadow::schedule_design: no such design");
  switches_.push_back(swap);
}

void FloatShadow::on_sample(const Scheduler& s, const SampleEvent& e) {
  if (samples_ > 0) {  // the HDL's words of the previous sample against the shadow's
    for (size_t j = 0; j < kAxes; ++j) {
      const double d = s.dac_pu()[j] - previous_pu_[j];
      sum_sq_ += d * d;
      max_pu_ = std::max(max_pu_, std::fabs(d));
    }
    ++compared_;
  }
  while (next_switch_ < switches_.size() && switches_[next_switch_].effect_clock <= e.clock)
    carry_state_over(controller_, *designs_[switches_[next_switch_++].to]);
  // The inputs the HDL latches at this tick: the plant's ADC words now, the references as words.
  Eigen::Vector4d x_m, x_ref;
  for (int j = 0; j < kAxes; ++j) {
    x_m[j] = fx::pu_of_word(s.plant().adc_words()[static_cast<size_t>(j)]);
    x_ref[j] = fx::pu_of_word(fx::word_of_pu(s.reference_pu()[static_cast<size_t>(j)], "amb_controller"));
  }
  const Eigen::Vector4d out = controller_.step(x_m, x_ref);
  for (int j = 0; j < kAxes; ++j) {
    previous_pu_[static_cast<size_t>(j)] = out[j];
    current_a_[static_cast<size_t>(j)] = out[j] * s.model().current_base_a;
  }
  ++samples_;
}

double FloatShadow::rms_difference_pu() const {
  return compared_ ? std::sqrt(sum_sq_ / static_cast<double>(compared_ * kAxes)) : 0.0;
}

}  // namespace amb::bench
