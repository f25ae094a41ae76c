// The float reference controller (host/controller, C++ double) as the controller in the loop,
// for `hil_bench --controller float` and `--compare-float`.
//
// It runs the same controller.json variant as the HDL, one step() per sample, with the same
// inputs the HDL latches at its tick (the ADC words, the references rounded to Q22 words as the
// HDL's x_ref_i port holds them: golden/fixed_point.h). Its outputs reach the plant at the same latency the HDL
// measured: DAC channel j is written at tick + dac_offsets[j] clocks, where the offsets are the
// DAC-write clocks of a probe run of the Verilated controller of the same variant, compensation
// and interpolator (measure_hdl_dac_offsets; they do not depend on the data). The values go to the
// plant in amperes, without the DAC's quantisation (Plant::set_current_reference_a; still clipped
// to its range), as a double-precision simulation would apply them.
#pragma once

#include <array>
#include <memory>
#include <vector>
#include <optional>
#include <string>

#include "amb_controller_model.h"
#include "bench/gain_schedule.h"
#include "bench/scheduler.h"
#include "controller/float_controller.h"
#include "model/bundle.h"

namespace amb::bench {

// Clocks from the tick to each DAC channel's write, as the Verilated controller does them
// (a probe of two samples with zero inputs). Throws std::runtime_error when a channel is never
// written.
// `controller_dir`: the design's folder (its controller/<variant>/lanes1 image), "" = the bundle's.
std::array<int, kAxes> measure_hdl_dac_offsets(const model::ModelBundle& bundle, const std::string& variant,
                                               bool compensation, verilated::Interpolator interpolator,
                                               const std::string& controller_dir = "");

// One design of the gain schedule as the float controller runs it: its system and the DAC offsets
// the HDL of that design has.
struct FloatDesign {
  std::shared_ptr<const controller::FloatController> controller;
  std::array<int, kAxes> dac_offsets{};
};

// Switches a float controller to another design's system, keeping its state vector (the designs'
// states were checked to be the same) and the compensation switch.
void carry_state_over(controller::FloatController& running, const controller::FloatController& design);

class FloatLoop final : public LoopController, public DesignFollower {
 public:
  FloatLoop(controller::FloatController controller, std::string variant, const std::array<int, kAxes>& dac_offsets);

  std::string implementation() const override { return "float"; }
  std::string variant() const override { return variant_; }
  bool compensation() const override { return controller_.compensation(); }
  bool quantised_dac() const override { return false; }
  void set_adc_words(const plant::Words& words) override;
  void set_reference_pu(int axis, double pu) override;
  void enable() override { enabled_ = true; }
  void run(uint64_t clocks, std::vector<DacWrite>& writes) override;
  LoopCounters counters() const override;

  const std::array<int, kAxes>& dac_offsets() const { return offsets_; }

  // Gain scheduling: the designs, indexed as the GainScheduler's; schedule_design switches the
  // system and the DAC offsets at the tick swap.effect_clock (the HDL's first sample on it).
  void set_designs(std::vector<FloatDesign> designs) { designs_ = std::move(designs); }
  void schedule_design(const DesignSwap& swap) override;

 private:
  controller::FloatController controller_;
  std::string variant_;
  std::array<int, kAxes> offsets_;
  int latency_max_ = 0, latency_min_ = 0;
  Eigen::Vector4d adc_pu_ = Eigen::Vector4d::Zero(), ref_pu_ = Eigen::Vector4d::Zero();
  Eigen::Vector4d latched_adc_ = Eigen::Vector4d::Zero(), latched_ref_ = Eigen::Vector4d::Zero();
  std::array<bool, kAxes> pending_{};
  std::array<double, kAxes> pending_pu_{};
  uint64_t pending_tick_ = 0;
  uint64_t next_edge_ = 0;
  uint64_t samples_ = 0, overruns_ = 0;
  bool enabled_ = false;
  std::vector<FloatDesign> designs_;
  std::vector<DesignSwap> switches_;   // pending, in order
  size_t next_switch_ = 0;
};

}  // namespace amb::bench
