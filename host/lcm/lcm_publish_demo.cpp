// lcm_publish_demo: publishes synthetic but exactly defined samples through amb::lcm::Publisher.
//
//   lcm_publish_demo --url URL [--samples N] [--rate HZ] [--counters-rate HZ]
//                    [--signals-csv FILE] [--counters-csv FILE]
//
// Used by tests/host_lcm (the log a file:// URL writes is decoded and checked field by field,
// against the CSV mirror and against the formulas below) and by hand with lcm-spy
// (scripts/lcm_spy.sh). It includes no LCM header: it is a user of the publisher like hil_bench.
//
// Sample k = 0 .. N-1 is at clock = 5000 k (Ts = 50 us at 100 MHz), t = clock x 10 ns;
// w = 2 pi 50 Hz, wave(A, p) = A sin(w t + p), axis (or mode) j = 0..3 has phase phi_j = j pi/2:
//   sensor_position_um[j]  = wave(100, phi_j)          sensor_position_pu  = .. / 500 (a 500 um gap)
//   bearing_position_um[j] = wave(80, phi_j + 0.1)     bearing_position_pu = .. / 500
//   current_reference_a[j] = wave(2.0, phi_j + 0.2)    coil_current_a[j]   = wave(1.9, phi_j + 0.3)
//   bearing_force_n[j]     = wave(300, phi_j + 0.4)
//   disturbance_force_n    = (600, -300) from k = N/2 on (a step), (0, 0) before
//   modal_weighting_x_um[j] = wave(10 / 2^j, phi_j + 0.5), modal_weighting_y_um[j] = wave(10 / 2^j, phi_j + 0.6),
//   modal_weighting_*_pu = .. / 500
//   has_float_controller = (k even); float_current_reference_a[j] = wave(2.1, phi_j + 0.7), NaN when odd
// Counters: samples = k + 1, compute_clocks = 1000 + k % 7 (max so far), adc_to_dac_latency_clocks =
//   300 + k % 5 (max so far), overruns = k / 1000, saturations = k / 100, touchdown = (k >= N/2),
//   real_time_factor = 0.5 + 0.25 sin(w t), wall_time_s = 2 t.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "lcm/publisher.h"
#include "lcm/signals.h"

namespace {

constexpr int64_t kSampleClocks = static_cast<int64_t>(amb::contract::kSampleClocks);  // Ts = 50 us
constexpr double kPi = 3.14159265358979323846;
constexpr double kOmega = 2.0 * kPi * 50.0;  // rad/s
constexpr double kAirGapUm = 500.0;

double wave(double amplitude, double phase, double t) { return amplitude * std::sin(kOmega * t + phase); }

amb::lcm::SignalSample signal_sample(int64_t k, int64_t n) {
  using amb::lcm::SignalSample;
  SignalSample s;
  s.clock = kSampleClocks * k;
  s.sample = k;
  const double t = amb::lcm::time_s_of_clock(s.clock);
  const bool step = k >= n / 2;
  for (int j = 0; j < 4; ++j) {
    const double phi = j * kPi / 2.0;
    s.sensor_position_um[j] = wave(100.0, phi, t);
    s.sensor_position_pu[j] = s.sensor_position_um[j] / kAirGapUm;
    s.bearing_position_um[j] = wave(80.0, phi + 0.1, t);
    s.bearing_position_pu[j] = s.bearing_position_um[j] / kAirGapUm;
    s.current_reference_a[j] = wave(2.0, phi + 0.2, t);
    s.coil_current_a[j] = wave(1.9, phi + 0.3, t);
    s.bearing_force_n[j] = wave(300.0, phi + 0.4, t);
    const double mode_amplitude = 10.0 / static_cast<double>(1 << j);
    s.modal_weighting_x_um[j] = wave(mode_amplitude, phi + 0.5, t);
    s.modal_weighting_x_pu[j] = s.modal_weighting_x_um[j] / kAirGapUm;
    s.modal_weighting_y_um[j] = wave(mode_amplitude, phi + 0.6, t);
    s.modal_weighting_y_pu[j] = s.modal_weighting_y_um[j] / kAirGapUm;
  }
  s.disturbance_force_n = {step ? 600.0 : 0.0, step ? -300.0 : 0.0};
  s.has_float_controller = k % 2 == 0;
  for (int j = 0; j < 4; ++j) {
    s.float_current_reference_a[j] = s.has_float_controller ? wave(2.1, j * kPi / 2.0 + 0.7, t)
                                                            : std::numeric_limits<double>::quiet_NaN();
  }
  return s;
}

amb::lcm::CounterSample counter_sample(int64_t k, int64_t n) {
  amb::lcm::CounterSample c;
  c.clock = kSampleClocks * k;
  const double t = amb::lcm::time_s_of_clock(c.clock);
  c.samples = k + 1;
  c.compute_clocks = static_cast<int32_t>(1000 + k % 7);
  c.compute_clocks_max = static_cast<int32_t>(1000 + std::min<int64_t>(k, 6));
  c.adc_to_dac_latency_clocks = static_cast<int32_t>(300 + k % 5);
  c.adc_to_dac_latency_max_clocks = static_cast<int32_t>(300 + std::min<int64_t>(k, 4));
  c.overruns = k / 1000;
  c.saturations = k / 100;
  c.touchdown = k >= n / 2;
  c.real_time_factor = 0.5 + 0.25 * std::sin(kOmega * t);
  c.wall_time_s = 2.0 * t;
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Publish synthetic AMB_SIGNALS / AMB_COUNTERS samples through amb::lcm::Publisher"};
  std::string url, signals_csv, counters_csv;
  int64_t samples = 2000;
  double rate_hz = 1000.0, counters_rate_hz = 100.0;
  app.add_option("--url", url, "LCM URL: memq://, file://FILE?mode=w, or udpm://... (private netns only here)")
      ->required();
  app.add_option("--samples", samples, "number of controller samples (50 us apart)")
      ->check(CLI::Range(int64_t{1}, int64_t{100000000}));
  app.add_option("--rate", rate_hz, "AMB_SIGNALS rate, Hz of simulated time");
  app.add_option("--counters-rate", counters_rate_hz, "AMB_COUNTERS rate, Hz of simulated time");
  app.add_option("--signals-csv", signals_csv, "also write every published AMB_SIGNALS message as a CSV row");
  app.add_option("--counters-csv", counters_csv, "also write every published AMB_COUNTERS message as a CSV row");
  CLI11_PARSE(app, argc, argv);

  try {
    amb::lcm::Publisher publisher(url, rate_hz, counters_rate_hz);
    publisher.mirror_to_csv(signals_csv, counters_csv);
    for (int64_t k = 0; k < samples; ++k) {
      publisher.publish(signal_sample(k, samples));
      publisher.publish(counter_sample(k, samples));
    }
    publisher.close();
    std::printf("lcm_publish_demo: %llu AMB_SIGNALS and %llu AMB_COUNTERS messages from %lld samples to %s\n",
                static_cast<unsigned long long>(publisher.signals_published()),
                static_cast<unsigned long long>(publisher.counters_published()), static_cast<long long>(samples),
                url.c_str());
  } catch (const amb::lcm::LcmError& e) {
    std::fprintf(stderr, "lcm_publish_demo: %s\n", e.what());
    return 2;
  }
  return 0;
}
