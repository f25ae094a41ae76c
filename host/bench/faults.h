// Faults the bench injects and watches (hil_bench --fault KIND, --on-overrun; docs/guarantees.md).
// Everything here runs per sample or per DAC write, never per clock, so it
// stays out of the scheduler's hot path.
//
//   sensor-stuck          sensor axis --fault-axis reads the ADC word it had at --fault-time
//                         from then on (a broken cable / frozen converter)
//   sensor-noise          sensor axis --fault-axis gets extra white noise, --fault-value pu rms
//                         (default 0.05 pu = 25 um), a new value each sample, seeded by --seed
//   current-limit         every coil current reference clipped to +-(--fault-value) pu of the
//                         maximum control current (default 0.3 pu): a coil current limit reached
//   amplifier-saturation  the power amplifier's voltage saturates: each current reference may move
//                         at most --fault-value pu per sample (default 0.01 pu / 50 us), a slew
//                         limit (di/dt = u/L with u at its rail)
//   blade-loss            a sudden unbalance: a force of --fault-value pu (default 0.3 pu) at
//                         bearing A rotating with the rotor (needs a turning rotor, --speed),
//                         held over each sample (200 samples a revolution at 6000 rpm)
//
// The outcome (FaultMonitor): "touchdown" (the rotor landed on the retainer bearings; time of the
// first contact after the fault), "recovered" (no contact; every sensor axis back within the
// stable band and staying there; time it re-entered the band), or "not recovered" (neither by
// the end of the run).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "bench/scheduler.h"

namespace amb::bench {

enum class FaultKind { kNone, kSensorStuck, kSensorNoise, kCurrentLimit, kAmplifierSaturation, kBladeLoss };

struct FaultSpec {
  FaultKind kind = FaultKind::kNone;
  double time_s = 0.0;    // onset (the first sample instant at or after it)
  int axis = 0;           // sensor faults: sensor axis 0..3
  double value = 0.0;     // see above (pu)
};

// "sensor-stuck" -> kSensorStuck ...; throws std::invalid_argument naming the choices.
FaultKind fault_kind_of(const std::string& name);
std::string fault_name(FaultKind kind);
const std::vector<std::string>& fault_names();
double default_fault_value(FaultKind kind);

// The controller as the plant sees it through a faulty sensor or amplifier: forwards everything
// to `inner`, altering the ADC words (sensor faults) or the DAC writes (current limit, amplifier
// saturation) from the onset on. The HDL is untouched: it sees what a real FPGA would see.
class FaultyController final : public LoopController {
 public:
  FaultyController(LoopController& inner, const FaultSpec& fault, uint64_t seed);

  std::string implementation() const override { return inner_.implementation(); }
  std::string variant() const override { return inner_.variant(); }
  bool compensation() const override { return inner_.compensation(); }
  bool quantised_dac() const override { return inner_.quantised_dac(); }
  void set_adc_words(const plant::Words& words) override;
  void set_reference_pu(int axis, double pu) override { inner_.set_reference_pu(axis, pu); }
  void enable() override { inner_.enable(); }
  void run(uint64_t clocks, std::vector<DacWrite>& writes) override;
  LoopCounters counters() const override { return inner_.counters(); }

  uint64_t altered_samples() const { return altered_samples_; }      // sensor faults
  uint64_t altered_dac_writes() const { return altered_writes_; }    // current limit / slew

 private:
  double normal();  // Box-Muller over a splitmix64 stream: the same bits on every platform

  LoopController& inner_;
  FaultSpec fault_;
  uint64_t onset_clock_ = 0;
  uint64_t next_sample_clock_ = 0;  // set_adc_words is called once per sample instant, in order
  uint64_t rng_;
  bool have_spare_ = false;
  double spare_ = 0.0;
  bool stuck_latched_ = false;
  int32_t stuck_word_ = 0;
  std::array<int64_t, kAxes> last_word_{};
  uint64_t altered_samples_ = 0, altered_writes_ = 0;
};

// blade-loss: the rotating force, added to the scheduler's disturbance at every sample instant.
class BladeLoss final : public Extension {
 public:
  BladeLoss(plant::Plant& plant, const FaultSpec& fault, double force_base_n);
  unsigned events() const override { return kSample; }
  void on_sample(const Scheduler& s, const SampleEvent& e) override;

 private:
  plant::Plant& plant_;
  uint64_t onset_clock_;
  double force_n_;
  double angle_rad_ = 0.0;
  uint64_t last_clock_ = 0;
  bool started_ = false;
};

// What happened after the fault (or after the start, for a run without one).
struct FaultOutcome {
  std::string outcome;                  // "touchdown" | "recovered" | "not recovered"
  double onset_s = 0.0;
  double outcome_time_s = 0.0;          // touchdown: first contact; recovered: back in the band
  double max_deviation_pu = 0.0;        // largest |x - x_ref| over the sensor axes after the onset
};

class FaultMonitor final : public Extension {
 public:
  FaultMonitor(double onset_s, double band_pu) : onset_clock_(sample_clock_at_or_after(onset_s)), band_pu_(band_pu) {}
  unsigned events() const override { return kPlantStep | kSample; }
  void on_plant_step(const Scheduler& s) override;
  void on_sample(const Scheduler& s, const SampleEvent& e) override;
  FaultOutcome outcome() const;

 private:
  uint64_t onset_clock_;
  double band_pu_;
  bool touched_ = false, outside_ = false, sampled_ = false;
  double touch_s_ = 0.0, back_in_s_ = 0.0, max_dev_ = 0.0;
};

// --on-overrun: watches the HDL's overrun counter at every sample instant; the first new overrun
// is remembered, and with stop_on_overrun the run stops there (report "stopped").
class OverrunWatch final : public Extension {
 public:
  explicit OverrunWatch(bool stop_on_overrun) : stop_(stop_on_overrun) {}
  unsigned events() const override { return kSample; }
  void on_sample(const Scheduler& s, const SampleEvent& e) override;
  bool seen() const { return seen_; }
  double first_s() const { return first_s_; }

 private:
  bool stop_;
  bool seen_ = false;
  double first_s_ = 0.0;
};

// Peak resident set size of this process so far, kB (getrusage ru_maxrss).
long peak_rss_kb();

}  // namespace amb::bench
