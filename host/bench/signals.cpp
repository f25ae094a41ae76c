#include "bench/signals.h"

#include <limits>

namespace amb::bench {

lcm::SignalSample signal_sample(const Scheduler& s) {
  const plant::Plant& p = s.plant();
  const plant::PlantModel& m = s.model();
  lcm::SignalSample out;
  out.clock = static_cast<int64_t>(s.clock());
  out.sample = static_cast<int64_t>(s.sample());
  const plant::Axes& sensor = p.sensor_displacement_m();
  const plant::Axes& bearing = p.bearing_displacement_m();
  for (size_t j = 0; j < kAxes; ++j) {
    out.sensor_position_um[j] = sensor[j] * 1e6;
    out.sensor_position_pu[j] = sensor[j] / m.position_base_m;
    out.bearing_position_um[j] = bearing[j] * 1e6;
    out.bearing_position_pu[j] = bearing[j] / m.position_base_m;
    out.current_reference_a[j] = p.current_reference_a()[j];
    out.coil_current_a[j] = p.coil_current_a()[j];
    out.bearing_force_n[j] = p.bearing_force_n()[j];
  }
  out.disturbance_force_n = {s.disturbance_x_n(), s.disturbance_y_n()};
  const auto wx_m = p.modal_weighting_factors_m('x');
  const auto wx_pu = p.modal_weighting_factors_pu('x');
  const auto wy_m = p.modal_weighting_factors_m('y');
  const auto wy_pu = p.modal_weighting_factors_pu('y');
  for (size_t n = 0; n < 4; ++n) {
    out.modal_weighting_x_um[n] = wx_m[n] * 1e6;
    out.modal_weighting_x_pu[n] = wx_pu[n];
    out.modal_weighting_y_um[n] = wy_m[n] * 1e6;
    out.modal_weighting_y_pu[n] = wy_pu[n];
  }
  return out;
}

lcm::CounterSample counter_sample(const Scheduler& s, double wall_s) {
  const LoopCounters& c = s.counters();
  lcm::CounterSample out;
  out.clock = static_cast<int64_t>(s.clock());
  out.samples = static_cast<int64_t>(c.samples);
  out.compute_clocks = c.compute_clocks_last;
  out.compute_clocks_max = c.compute_clocks_max;
  out.adc_to_dac_latency_clocks = c.adc_to_dac_clocks_last;
  out.adc_to_dac_latency_max_clocks = c.adc_to_dac_clocks_max;
  out.overruns = static_cast<int64_t>(c.overruns);
  out.saturations = static_cast<int64_t>(c.mac_saturations + c.interp_saturations);
  out.touchdown = s.plant().touchdown().any();
  out.wall_time_s = wall_s;
  out.real_time_factor = wall_s > 0.0 ? s.time_s() / wall_s : std::numeric_limits<double>::quiet_NaN();
  return out;
}

}  // namespace amb::bench
