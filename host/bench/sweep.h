// The commissioning measurement (`hil_bench --scenario sweep`): a small periodic multisine current
// summed into the plant input on top of the controller's DAC current, one bearing axis at a time,
// and per axis the input sensitivity S = u / d and the open loop L = -c / u estimated from the
// recorded signals (d the excitation, c the DAC current, u = c + d the amplifiers' input), with
// their coherence, the peak of |S| and its ISO 14839-3 zone. docs/commissioning.md says why a
// multisine, how the amplitude was chosen and how the estimate relates to the generator's model.
//
// Time: the excitation changes at the sample instants only (one value per 50 us sample, held):
// the value of sample k for channel j rides on that channel's DAC write of sample k
// (Scheduler::set_excitation), so d and c reach the plant together. The sample's pair (c, u) is
// read at the next sample instant, when the plant holds that write.
#pragma once

#include <array>
#include <complex>
#include <cstdint>
#include <string>
#include <vector>

#include "bench/iso14839.h"
#include "bench/scheduler.h"

namespace amb::bench {

// Bearing axes in the bench's channel order (DAC channel j, gen's BEARING_AXES with "_" for ".").
inline constexpr std::array<const char*, kAxes> kBearingAxisNames = {"bearing_a_x", "bearing_a_y", "bearing_b_x",
                                                                     "bearing_b_y"};
// -1 when `name` is neither an axis name nor its index 0..3.
int bearing_axis_of(const std::string& name);

// The command line's limits (Sweep::check; hil_bench declares them from these).
inline constexpr int kMinPeriodSamples = 256, kMaxPeriodSamples = 65536;
inline constexpr int kMinPeriods = 2, kMaxPeriods = 64;
inline constexpr double kMaxSweepRmsPu = 0.2;

struct SweepOptions {
  std::vector<int> axes{0, 1, 2, 3};  // excited one after the other, in this order
  int period_samples = 4096;          // N: lines on the grid 20 kHz / N (4.88 Hz)
  int transient_periods = 1;          // left out of the estimate (the loop settles to the new axis)
  int periods = 8;                    // averaged (Welch segments); >= 2 for a coherence (docs/commissioning.md)
  double rms_pu = 0.05;               // excitation rms, pu of the maximum control current (docs/commissioning.md)
  double f_min_hz = 5.0, f_max_hz = 2500.0;
  int target_lines = 80;              // log-spaced targets, rounded to the grid (duplicates dropped)
};

// One period of a multisine on the grid fs / N: equal amplitudes; phases from Schroeder's
// formula (phi_m = -pi m (m + 1) / M) improved by clip-and-reproject passes, which lower the crest
// factor of the log-spaced lines (~3.8 with Schroeder's alone) without a random phase draw.
class Multisine {
 public:
  Multisine(int period_samples, double sample_hz, double f_min_hz, double f_max_hz, int target_lines, double rms);
  int period_samples() const { return n_; }
  const std::vector<int>& bins() const { return bins_; }        // k_m: frequency k_m fs / N
  std::vector<double> frequencies_hz() const;
  double line_amplitude() const { return amplitude_; }
  double value(int n) const { return values_[static_cast<size_t>(n % n_)]; }
  double peak() const { return peak_; }
  const std::vector<double>& phases() const { return phases_; }

 private:
  int n_;
  double sample_hz_, amplitude_ = 0.0, peak_ = 0.0;
  std::vector<int> bins_;
  std::vector<double> values_, phases_;
};

// The estimate of one axis at the excited lines.
struct AxisResponse {
  int axis = 0;
  std::vector<double> frequencies_hz;
  std::vector<std::complex<double>> sensitivity;  // S = S_du / S_dd (H1)
  std::vector<std::complex<double>> open_loop;    // L = -S_dc / S_du
  std::vector<double> coherence;                  // |S_du|^2 / (S_dd S_uu)
  int averages = 0;
  double peak_magnitude = 0.0, peak_hz = 0.0;
  std::string zone;
  uint64_t clipped_samples = 0;    // samples whose sum the amplifiers' range clipped
  double max_current_pu = 0.0;     // largest |u| of the axis while measured
  uint64_t first_sample = 0, last_sample = 0;  // the averaged samples (inclusive)
};

class Sweep final : public Extension, public ExcitationSource {
 public:
  // Throws std::invalid_argument (one line naming the --sweep option) for options that do not work.
  Sweep(const SweepOptions& options, double current_base_a);
  // The same checks without building the signal.
  static void check(const SweepOptions& options);
  // The run's length for these options: every axis's periods and the one sample more that reads
  // the last write.
  static uint64_t run_samples(const SweepOptions& options);
  const SweepOptions& options() const { return options_; }
  const Multisine& multisine() const { return signal_; }
  uint64_t run_samples() const { return run_samples(options_); }
  double current_a(int channel, uint64_t sample) const override;
  unsigned events() const override { return kSample; }
  void on_sample(const Scheduler& s, const SampleEvent& e) override;
  // Per excited axis, in run order; an axis whose samples the run did not reach is left out.
  std::vector<AxisResponse> estimate() const;

 private:
  uint64_t axis_samples() const { return axis_samples(options_); }
  static uint64_t axis_samples(const SweepOptions& options);
  SweepOptions options_;
  double base_a_;
  Multisine signal_;
  struct Record {
    std::vector<double> d, c, u;
    uint64_t clipped = 0;
    double max_abs_u = 0.0;
  };
  std::vector<Record> records_;  // per excited axis, the averaged periods
};

}  // namespace amb::bench
