#include "bench/scheduler.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace amb::bench {

uint64_t sample_clock_at_or_after(double t_s) {
  if (!(t_s >= 0.0) || !std::isfinite(t_s)) throw std::invalid_argument("a scheduled time must be finite and >= 0 s");
  // Round to the nearest clock first so that e.g. 0.005 s is exactly sample 100.
  const auto clock = static_cast<uint64_t>(std::llround(t_s * static_cast<double>(kClockHz)));
  return (clock + kSampleClocks - 1) / kSampleClocks * kSampleClocks;
}

Scheduler::Scheduler(const plant::PlantModel& model, plant::Plant& plant, LoopController& controller)
    : model_(model), plant_(plant), controller_(controller) {
  if (plant_.steps() != 0) throw std::logic_error("Scheduler: the plant must start at t = 0 (call reset())");
  if (plant_.step_clocks() <= 0 || kSampleClocks % static_cast<uint64_t>(plant_.step_clocks()) != 0)
    throw std::invalid_argument("Scheduler: the plant step (" + std::to_string(plant_.step_clocks()) +
                                " clocks) must divide the sample period of 5000 clocks");
  writes_.reserve(256);
}

void Scheduler::add(Extension& extension) {
  const unsigned e = extension.events();
  if (e & Extension::kClock) clock_ext_.push_back(&extension);
  if (e & Extension::kPlantStep) step_ext_.push_back(&extension);
  if (e & Extension::kSample) sample_ext_.push_back(&extension);
  if (e & Extension::kDacWrite) dac_ext_.push_back(&extension);
  all_ext_.push_back(&extension);
}

void Scheduler::schedule_reference(double time_s, int axis, double pu) {
  if (axis < 0 || axis >= kAxes) throw std::invalid_argument("schedule_reference: sensor axis 0..3");
  if (!std::isfinite(pu)) throw std::invalid_argument("schedule_reference: the reference must be finite");
  actions_.push_back({sample_clock_at_or_after(time_s), Action::Kind::kReference, axis, pu, 0.0});
}

void Scheduler::schedule_disturbance(double time_s, double fx, double fy) {
  if (!std::isfinite(fx) || !std::isfinite(fy)) throw std::invalid_argument("schedule_disturbance: finite forces only");
  actions_.push_back({sample_clock_at_or_after(time_s), Action::Kind::kDisturbance, 0, fx, fy});
}

void Scheduler::schedule_speed(double time_s, double rpm) {
  if (!std::isfinite(rpm)) throw std::invalid_argument("schedule_speed: the speed must be finite");
  actions_.push_back({sample_clock_at_or_after(time_s), Action::Kind::kSpeed, 0, rpm, 0.0});
}

void Scheduler::schedule_speed_ramp(double start_rpm, double end_rpm, double end_time_s) {
  if (!std::isfinite(start_rpm) || !std::isfinite(end_rpm))
    throw std::invalid_argument("schedule_speed_ramp: the speeds must be finite");
  const uint64_t end = sample_clock_at_or_after(end_time_s);
  if (end == 0) throw std::invalid_argument("schedule_speed_ramp: the ramp must end after t = 0");
  ramp_start_rpm_ = start_rpm;
  ramp_end_rpm_ = end_rpm;
  ramp_end_clock_ = end;
}

void Scheduler::request_stop(const std::string& reason) const {
  if (stop_reason_.empty()) stop_reason_ = reason.empty() ? "stopped" : reason;
}

void Scheduler::apply_actions(uint64_t clock) {
  if (ramp_end_clock_ > 0) {
    const double f = static_cast<double>(std::min(clock, ramp_end_clock_)) / static_cast<double>(ramp_end_clock_);
    plant_.set_speed_rpm(clock >= ramp_end_clock_ ? ramp_end_rpm_ : ramp_start_rpm_ + (ramp_end_rpm_ - ramp_start_rpm_) * f);
  }
  while (next_action_ < actions_.size() && actions_[next_action_].clock <= clock) {
    const Action& a = actions_[next_action_++];
    switch (a.kind) {
      case Action::Kind::kReference:
        reference_pu_[static_cast<size_t>(a.axis)] = a.value;
        controller_.set_reference_pu(a.axis, a.value);
        break;
      case Action::Kind::kDisturbance:
        disturbance_x_n_ = a.value;
        disturbance_y_n_ = a.value_y;
        plant_.set_disturbance_n(a.value, a.value_y);
        break;
      case Action::Kind::kSpeed:
        plant_.set_speed_rpm(a.value);
        break;
    }
  }
}

void Scheduler::sample_instant(uint64_t clock) {
  apply_actions(clock);
  counters_ = controller_.counters();
  const SampleEvent event{clock, clock / kSampleClocks, seconds_of_clock(clock)};
  for (Extension* e : sample_ext_) e->on_sample(*this, event);
  controller_.set_adc_words(plant_.adc_words());
}

namespace {
using TimingClock = std::chrono::steady_clock;
double seconds_since(TimingClock::time_point t0) {
  return std::chrono::duration<double>(TimingClock::now() - t0).count();
}
}  // namespace

void Scheduler::run_edges(uint64_t clocks) {
  if (clock_ext_.empty()) {
    if (timing_on_) {
      const auto t0 = TimingClock::now();
      controller_.run(clocks, writes_);
      timing_.controller_s += seconds_since(t0);
    } else {
      controller_.run(clocks, writes_);
    }
    next_edge_ += clocks;
    return;
  }
  for (uint64_t i = 0; i < clocks; ++i) {
    if (timing_on_) {
      const auto t0 = TimingClock::now();
      controller_.run(1, writes_);
      timing_.controller_s += seconds_since(t0);
    } else {
      controller_.run(1, writes_);
    }
    for (Extension* e : clock_ext_) e->on_clock(*this, next_edge_);
    ++next_edge_;
  }
}

void Scheduler::apply_dac_writes() {
  if (writes_.empty()) return;
  for (const DacWrite& w : writes_) {
    const auto j = static_cast<size_t>(w.channel);
    dac_pu_[j] = w.pu;
    dac_words_[j] = static_cast<int32_t>(w.word);
    dac_hold_max_ = std::max(dac_hold_max_, plant_clock_ - w.clock);
    if (excitation_) excitation_a_[j] = excitation_->current_a(w.channel, w.tick_clock / kSampleClocks);
    for (Extension* e : dac_ext_) e->on_dac_write(*this, w);
  }
  if (excitation_) plant_.set_current_excitation_a(excitation_a_);
  if (controller_.quantised_dac()) {
    plant_.set_current_reference_words(dac_words_);
  } else {
    const double base = model_.current_base_a;
    plant_.set_current_reference_a({dac_pu_[0] * base, dac_pu_[1] * base, dac_pu_[2] * base, dac_pu_[3] * base});
  }
  writes_.clear();
}

void Scheduler::run(uint64_t clocks) {
  if (ran_) throw std::logic_error("Scheduler::run: call it once per scheduler");
  ran_ = true;
  std::stable_sort(actions_.begin(), actions_.end(),
                   [](const Action& a, const Action& b) { return a.clock < b.clock; });
  const auto step = static_cast<uint64_t>(plant_.step_clocks());
  planned_clocks_ = (clocks + step - 1) / step * step;
  const auto run_t0 = TimingClock::now();

  for (Extension* e : all_ext_) e->on_start(*this);
  // Clock 0: the first tick, with the plant at t = 0.
  sample_instant(0);
  controller_.enable();
  run_edges(1);  // edge 0
  apply_dac_writes();

  while (plant_clock_ < planned_clocks_ && !stopped()) {
    if (timing_on_) {
      const auto t0 = TimingClock::now();
      plant_.step();
      timing_.plant_s += seconds_since(t0);
      ++timing_.plant_steps;
    } else {
      plant_.step();
    }
    plant_clock_ += step;
    for (Extension* e : step_ext_) e->on_plant_step(*this);
    if (plant_clock_ % kSampleClocks == 0) sample_instant(plant_clock_);
    run_edges(step);  // edges plant_clock_ - step + 1 .. plant_clock_
    apply_dac_writes();
  }
  counters_ = controller_.counters();
  for (Extension* e : all_ext_) e->on_finish(*this);
  timing_.total_s = seconds_since(run_t0);
}

}  // namespace amb::bench
