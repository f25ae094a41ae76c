// The figures a run is judged by (the report's response keys), gathered as an extension.
//
// Sensor one is sensor A, x (the paper's "sensor one, at the 4th node"); positions are the
// plant's sensor displacements after the sensor filter, without the measurement noise (what the
// CSV's sensor_position columns hold). Errors are position minus the reference in force at that
// instant. Peaks and the largest coil current are taken at every plant step (5 us), settling and
// the steady state at the sample instants (50 us).
//
//   sensor1_peak_pu        max |x1| over the run
//   sensor1_peak_error_pu  max |x1 - x1_ref| from the event on (the disturbance's peak
//                          displacement; for a reference step the largest deviation after it)
//   overshoot_pu           for a reference step: max (x1 - x1_ref) x sign(step) after the event
//                          (0 when the response never passes the reference)
//   settling_time_s        from the event to the last sample instant with |x1 - x1_ref| > band;
//                          null when it is still outside the band at the end
//   steady_state_error_pu  mean of (x1 - x1_ref) over the final window (noise averages out)
//   steady_state_rms_pu    rms of (x1 - x1_ref) over the final window
//   final_window_max_error_pu  max |x - x_ref| of every sensor axis over the final window
//   final_window_samples   sample instants in the final window; when 0 (a run that stopped
//                          before its final window) the three figures above were not measured:
//                          empty, written as null in the report, never 0
//   stable                 every value finite, no touchdown, and in the final window every
//                          sensor axis within stable_band_pu of its reference
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include "bench/modal_damping.h"
#include "bench/scheduler.h"

namespace amb::bench {

// The bands a run is judged by. Settling, "back within 1 % of its reference", is read as 1 % of
// 1 pu (5 um): a disturbance's reference is 0, and 1 % of 0 would be no band at all. "stable": in
// the final window every sensor axis within 0.05 pu (25 um, a tenth of the retainer clearance) of
// its reference; a diverging or limit-cycling loop is far outside it.
inline constexpr double kSettlingBandPu = 0.01;
inline constexpr double kStableBandPu = 0.05;

struct MetricsOptions {
  uint64_t event_clock = 0;        // sample instant of the scenario's step (0: none / at start)
  double reference_step_pu = 0.0;  // signed size of a reference step at sensor one (0: none)
  double settling_band_pu = 0.01;
  double stable_band_pu = 0.05;
  uint64_t final_window_clocks = 0;  // the last clocks of the run for the steady-state figures
  uint64_t run_clocks = 0;           // planned length of the run
};

struct Metrics {
  bool finite = true;
  bool touchdown = false;
  double touchdown_first_s = -1.0;
  double sensor1_peak_pu = 0.0, sensor1_peak_time_s = 0.0;
  double sensor1_peak_error_pu = 0.0;
  double overshoot_pu = 0.0;
  std::optional<double> settling_time_s;
  std::optional<double> steady_state_error_pu, steady_state_rms_pu;
  std::optional<double> final_window_max_error_pu;   // over every sensor axis (inf: not finite)
  uint64_t final_window_samples = 0;
  double max_current_a = 0.0;
  double max_bearing_displacement_pu = 0.0;
  bool stable = false;
  ModalDecay modal_decay;   // each bending mode's rms, final window vs the one before (modal_damping.h)
};

class MetricsExtension final : public Extension {
 public:
  explicit MetricsExtension(const MetricsOptions& options) : options_(options) {}
  unsigned events() const override { return kPlantStep | kSample; }
  void on_plant_step(const Scheduler& s) override;
  void on_sample(const Scheduler& s, const SampleEvent& e) override;
  void on_finish(const Scheduler& s) override;
  const Metrics& metrics() const { return m_; }

 private:
  MetricsOptions options_;
  Metrics m_;
  uint64_t last_outside_ = 0;
  bool outside_at_end_ = false, any_after_event_ = false, ever_outside_ = false;
  double window_sum_ = 0.0, window_sum_sq_ = 0.0, window_max_error_ = 0.0;
  uint64_t window_n_ = 0;
  ModalDecayTracker decay_;
};

}  // namespace amb::bench
