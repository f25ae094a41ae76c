#include "bench/float_loop.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "bench/hdl_loop.h"
#include "golden/fixed_point.h"

namespace amb::bench {

std::array<int, kAxes> measure_hdl_dac_offsets(const model::ModelBundle& bundle, const std::string& variant,
                                               bool compensation, verilated::Interpolator interpolator,
                                               const std::string& controller_dir) {
  HdlLoopOptions o;
  o.program = bundle.controller_program(variant, o.lanes, controller_dir);
  o.table_dir = bundle.interp_dir();
  o.variant = variant;
  o.compensation = compensation;
  o.interpolator = interpolator;
  HdlLoop probe(o);
  std::vector<DacWrite> writes;
  writes.reserve(64);
  probe.set_adc_words({0, 0, 0, 0});
  probe.enable();
  probe.run(2 * kSampleClocks, writes);
  std::array<int, kAxes> offsets{-1, -1, -1, -1};
  for (const DacWrite& w : writes) {
    const int offset = static_cast<int>(w.clock - w.tick_clock);
    int& slot = offsets[static_cast<size_t>(w.channel)];
    if (slot < 0) slot = offset;
    else if (slot != offset)
      throw std::runtime_error("controller " + variant + ": DAC channel " + std::to_string(w.channel) +
                               " was written at different offsets (" + std::to_string(slot) + ", " +
                               std::to_string(offset) + " clocks) in two samples");
  }
  for (int j = 0; j < kAxes; ++j)
    if (offsets[static_cast<size_t>(j)] < 0)
      throw std::runtime_error("controller " + variant + ": the HDL never wrote DAC channel " + std::to_string(j) +
                               " in two samples (program and compensation switch do not match?)");
  return offsets;
}

FloatLoop::FloatLoop(controller::FloatController controller, std::string variant,
                     const std::array<int, kAxes>& dac_offsets)
    : controller_(std::move(controller)), variant_(std::move(variant)), offsets_(dac_offsets) {
  for (int o : offsets_)
    if (o < 1 || o >= static_cast<int>(kSampleClocks))
      throw std::invalid_argument("FloatLoop: a DAC offset must lie in [1, 5000) clocks");
  latency_max_ = *std::max_element(offsets_.begin(), offsets_.end());
  latency_min_ = latency_max_;
  controller_.reset();
}

void carry_state_over(controller::FloatController& running, const controller::FloatController& design) {
  const Eigen::VectorXd x = running.state();
  const bool compensation = running.compensation();
  running = design;
  running.set_compensation(compensation);
  running.set_state(x);
}

void FloatLoop::schedule_design(const DesignSwap& swap) {
  if (swap.to >= designs_.size() || !designs_[swap.to].controller)
    throw std::logic_error("FloatLoop::schedule_design: no such design");
  switches_.push_back(swap);
}

void FloatLoop::set_adc_words(const plant::Words& words) {
  for (int j = 0; j < kAxes; ++j)
    adc_pu_[j] = fx::pu_of_word(words[static_cast<size_t>(j)]);
}

void FloatLoop::set_reference_pu(int axis, double pu) {
  // The HDL holds the reference as a Q22 word: give the float controller the same input.
  ref_pu_[axis] = fx::pu_of_word(fx::word_of_pu(pu, "amb_controller"));
}

void FloatLoop::run(uint64_t clocks, std::vector<DacWrite>& writes) {
  const uint64_t first = next_edge_, last = next_edge_ + clocks - 1;  // edges [first, last]
  next_edge_ += clocks;
  if (!enabled_) return;
  auto emit = [&](uint64_t upto) {
    for (int j = 0; j < kAxes; ++j) {
      const auto jj = static_cast<size_t>(j);
      const uint64_t at = pending_tick_ + static_cast<uint64_t>(offsets_[jj]);
      if (pending_[jj] && at <= upto) {
        DacWrite w;
        w.clock = at;
        w.tick_clock = pending_tick_;
        w.channel = j;
        w.pu = pending_pu_[jj];
        const double scaled = std::round(w.pu / fx::kLsbPu);
        w.word = static_cast<int64_t>(std::clamp(scaled, static_cast<double>(fx::min_of(fx::kVariableBits)),
                                                 static_cast<double>(fx::max_of(fx::kVariableBits))));
        writes.push_back(w);
        pending_[jj] = false;
      }
    }
  };
  // Ticks inside [first, last]: every multiple of the sample period.
  uint64_t tick = (first + kSampleClocks - 1) / kSampleClocks * kSampleClocks;
  for (; tick <= last; tick += kSampleClocks) {
    emit(tick - 1);
    for (bool p : pending_)
      if (p) ++overruns_;  // cannot happen: every offset < Ts
    while (next_switch_ < switches_.size() && switches_[next_switch_].effect_clock <= tick) {
      const FloatDesign& d = designs_[switches_[next_switch_++].to];
      carry_state_over(controller_, *d.controller);
      offsets_ = d.dac_offsets;
      latency_max_ = std::max(latency_max_, *std::max_element(offsets_.begin(), offsets_.end()));
      latency_min_ = std::min(latency_min_, *std::max_element(offsets_.begin(), offsets_.end()));
    }
    latched_adc_ = adc_pu_;
    latched_ref_ = ref_pu_;
    const Eigen::Vector4d out = controller_.step(latched_adc_, latched_ref_);
    for (int j = 0; j < kAxes; ++j) {
      pending_[static_cast<size_t>(j)] = true;
      pending_pu_[static_cast<size_t>(j)] = out[j];
    }
    pending_tick_ = tick;
    ++samples_;
  }
  emit(last);
}

LoopCounters FloatLoop::counters() const {
  LoopCounters c;
  c.samples = samples_;
  c.overruns = overruns_;
  c.compute_clocks_last = c.compute_clocks_max = 0;  // no hardware: nothing computes in clocks
  c.adc_to_dac_clocks_last = latency_max_;
  c.adc_to_dac_clocks_max = latency_max_;
  c.adc_to_dac_clocks_min = latency_min_;
  return c;
}

}  // namespace amb::bench
