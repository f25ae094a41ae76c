// The float reference controller as a shadow of the HDL (--compare-float): at every sample it
// steps the C++ double controller (host/controller) on exactly the inputs the HDL latches at that
// tick (the plant's ADC words, the references as Q22 words), open loop, and compares its outputs
// with the DAC words the HDL wrote for the same sample: the paper's ModelSim-versus-Matlab check
// on identical inputs, sample by sample. Its current references also fill the signals'
// float_current_reference_a (CSV, LCM).
//
// Timing: the HDL writes sample k's DAC words before tick k + 1 (no overrun), so at sample
// instant k + 1 the scheduler's DAC values are sample k's; they are compared with the shadow's
// outputs of tick k. Register it before the SignalSink so that the sink sees this sample's values.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "bench/gain_schedule.h"
#include "bench/scheduler.h"
#include "controller/float_controller.h"

namespace amb::bench {

// Gain scheduling: the shadow follows the schedule as the HDL does (set_designs, indexed as the
// GainScheduler's designs): at the sample whose tick is swap.effect_clock it switches to that
// design's system, keeping its state, so each sample is compared on the HDL's design of it.
class FloatShadow final : public Extension, public DesignFollower {
 public:
  explicit FloatShadow(controller::FloatController controller) : controller_(std::move(controller)) {
    controller_.reset();
  }
  unsigned events() const override { return kSample; }
  void on_sample(const Scheduler& s, const SampleEvent& e) override;

  // Current references of the latest sample, A (NaN before the first).
  const std::array<double, kAxes>& current_reference_a() const { return current_a_; }
  bool active() const { return samples_ > 0; }
  double rms_difference_pu() const;  // over every DAC channel and compared sample
  double max_difference_pu() const { return max_pu_; }
  uint64_t compared() const { return compared_; }

  void set_designs(std::vector<std::shared_ptr<const controller::FloatController>> designs) {
    designs_ = std::move(designs);
  }
  void schedule_design(const DesignSwap& swap) override;

 private:
  controller::FloatController controller_;
  std::array<double, kAxes> previous_pu_{};
  std::array<double, kAxes> current_a_{};
  uint64_t samples_ = 0, compared_ = 0;
  double sum_sq_ = 0.0, max_pu_ = 0.0;
  std::vector<std::shared_ptr<const controller::FloatController>> designs_;
  std::vector<DesignSwap> switches_;
  size_t next_switch_ = 0;
};

}  // namespace amb::bench
