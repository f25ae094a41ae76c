#include "bench/metrics.h"

#include <algorithm>
#include <cmath>

namespace amb::bench {

void MetricsExtension::on_plant_step(const Scheduler& s) {
  const plant::Plant& p = s.plant();
  const double base = s.model().position_base_m;
  const double x1 = p.sensor_displacement_m()[0] / base;
  bool finite = std::isfinite(x1);
  if (std::fabs(x1) > m_.sensor1_peak_pu) {
    m_.sensor1_peak_pu = std::fabs(x1);
    m_.sensor1_peak_time_s = s.time_s();
  }
  if (s.clock() > options_.event_clock || options_.event_clock == 0) {
    const double e = x1 - s.reference_pu()[0];
    m_.sensor1_peak_error_pu = std::max(m_.sensor1_peak_error_pu, std::fabs(e));
    if (options_.reference_step_pu != 0.0)
      m_.overshoot_pu = std::max(m_.overshoot_pu, options_.reference_step_pu > 0.0 ? e : -e);
  }
  for (size_t j = 0; j < kAxes; ++j) {
    finite = finite && std::isfinite(p.coil_current_a()[j]) && std::isfinite(p.bearing_displacement_m()[j]);
    m_.max_current_a = std::max(m_.max_current_a, std::fabs(p.coil_current_a()[j]));
    m_.max_bearing_displacement_pu = std::max(m_.max_bearing_displacement_pu, std::fabs(p.bearing_displacement_m()[j]) / base);
  }
  if (!finite) {
    m_.finite = false;
    s.request_stop("the plant state is no longer finite (diverged)");
  }
}

void MetricsExtension::on_sample(const Scheduler& s, const SampleEvent& ev) {
  const plant::Plant& p = s.plant();
  const double base = s.model().position_base_m;
  const double e1 = p.sensor_displacement_m()[0] / base - s.reference_pu()[0];
  if (ev.clock >= options_.event_clock) {
    any_after_event_ = true;
    const bool outside = !(std::fabs(e1) <= options_.settling_band_pu);
    if (outside) {
      last_outside_ = ev.clock;
      ever_outside_ = true;
    }
    outside_at_end_ = outside;
  }
  const uint64_t window_start =
      options_.run_clocks > options_.final_window_clocks ? options_.run_clocks - options_.final_window_clocks : 0;
  decay_.on_sample(p, ev.clock, window_start, options_.final_window_clocks, options_.event_clock);
  if (ev.clock >= window_start && ev.clock > options_.event_clock) {
    window_sum_ += e1;
    window_sum_sq_ += e1 * e1;
    ++window_n_;
    for (size_t j = 0; j < kAxes; ++j) {
      const double e = p.sensor_displacement_m()[j] / base - s.reference_pu()[j];
      window_max_error_ = std::max(window_max_error_, std::isfinite(e) ? std::fabs(e) : INFINITY);
    }
  }
}

void MetricsExtension::on_finish(const Scheduler& s) {
  const plant::TouchdownState& t = s.plant().touchdown();
  m_.touchdown = t.any();
  double first = -1.0;
  for (int b = 0; b < 2; ++b)
    if (t.touched[static_cast<size_t>(b)] && (first < 0.0 || t.first_contact_s[static_cast<size_t>(b)] < first))
      first = t.first_contact_s[static_cast<size_t>(b)];
  m_.touchdown_first_s = first;
  if (any_after_event_ && !outside_at_end_ && !s.stopped()) {
    // The first sample instant after the last one outside the band, from the event.
    m_.settling_time_s = ever_outside_ ? seconds_of_clock(last_outside_ + kSampleClocks - options_.event_clock) : 0.0;
  }
  m_.final_window_samples = window_n_;
  if (window_n_ > 0) {   // else not measured: the figures stay empty (null in the report)
    m_.steady_state_error_pu = window_sum_ / static_cast<double>(window_n_);
    m_.steady_state_rms_pu = std::sqrt(window_sum_sq_ / static_cast<double>(window_n_));
    m_.final_window_max_error_pu = window_max_error_;
  }
  m_.modal_decay = decay_.result(seconds_of_clock(options_.final_window_clocks));
  m_.stable = m_.finite && !m_.touchdown && !s.stopped() && window_n_ > 0 &&
              window_max_error_ <= options_.stable_band_pu;
}

}  // namespace amb::bench
