// The scheduler's standard extensions: per-sample signals out (CSV, LCM, trajectory kept for
// comparisons), wall-clock pacing (--realtime) and the progress bar (stderr, terminals only).
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "bench/output_file.h"
#include "bench/scheduler.h"
#include "bench/signals.h"
#include "lcm/publisher.h"

namespace amb::bench {
class FloatShadow;
class GainScheduler;
}

namespace amb::bench {

// Sensor positions (pu, axis order) at every sample instant: what --compare-float compares.
struct Trajectory {
  std::vector<uint64_t> clock;
  std::vector<std::array<double, kAxes>> sensor_pu;
};

// Builds the SignalSample once per sample and hands it to the CSV, the LCM publishers and the
// trajectory. Everything is opened by the constructor / add_publisher (so a bad path or URL fails
// before the run starts) and closed by close() (also called by on_finish and the destructor).
class SignalSink final : public Extension {
 public:
  SignalSink() = default;
  ~SignalSink() override;
  // CSV of one row per sample (host/lcm/sample_csv.h columns), written whole or not at all
  // (bench/output_file.h): close() puts it in place, the destructor without close() removes it.
  // Throws OutputError (also from on_sample, when a write fails).
  void open_csv(const std::string& path);
  // Publish on `url` at `rate_hz` of simulated time. Throws lcm::LcmError.
  void add_publisher(const std::string& url, double rate_hz);
  void keep_trajectory(uint64_t expected_samples);
  // Fill the float-controller fields of every sample from this shadow (added before the sink).
  void use_shadow(const FloatShadow* shadow) { shadow_ = shadow; }
  // A run with a speed ramp: two more CSV columns after the LCM fields (call before open_csv),
  // rotor_speed_rpm (the plant's speed at the sample) and controller_design_speed_rpm (the design
  // the sample runs on). The LCM messages are unchanged.
  void use_gain_schedule(const GainScheduler* schedule) { schedule_ = schedule; }
  // A run on the full plant (--plant full): the bending modes beyond the 4th that the LCM fields
  // cannot hold, as more CSV columns after the others (call before open_csv), in the LCM fields'
  // naming and order: modal_weighting_x_um[4..], modal_weighting_x_pu[4..], then the same for y
  // (plant::Plant::bending_mode_weighting_m/_pu of `plant`). The LCM messages are unchanged.
  void use_bending_modes_beyond_4(const plant::Plant& plant);
  // A run with an excitation at the plant input (the sweep): eight more CSV columns after all
  // the others (call before open_csv), excitation_a[0..3] and dac_current_a[0..3]: what the plant
  // holds at the sample instant (the latest DAC write's excitation and the DAC's current alone;
  // current_reference_a is their sum). The LCM messages are unchanged.
  void use_excitation() { excitation_ = true; }
  // --csv-words: eight more CSV columns after all the others (call before open_csv), adc_word[0..3]
  // (the plant's ADC words presented at this sample's tick, sensor axis order) and dac_word[0..3]
  // (the Q22 DAC words the plant holds at the sample instant: row k holds the writes of sample
  // k - 1), as signed integers. The LCM messages are unchanged.
  void use_words() { words_ = true; }
  unsigned events() const override { return kSample; }
  void on_start(const Scheduler& s) override;
  void on_sample(const Scheduler& s, const SampleEvent& e) override;
  void on_finish(const Scheduler& s) override;
  void close();
  const Trajectory& trajectory() const { return trajectory_; }
  uint64_t rows() const { return rows_; }
  // Per publisher: its URL and the bytes of the events it published (lcm::Publisher::event_bytes).
  std::vector<std::pair<std::string, uint64_t>> published_bytes() const;

 private:
  std::unique_ptr<OutputFile> csv_out_;  // --csv: a temporary file renamed over the target by close()
  std::FILE* csv_ = nullptr;
  std::vector<char> csv_buffer_;
  std::vector<std::unique_ptr<lcm::Publisher>> publishers_;
  bool keep_ = false;
  const FloatShadow* shadow_ = nullptr;
  const GainScheduler* schedule_ = nullptr;
  std::array<int, 2> modes_beyond_4_{0, 0};
  bool excitation_ = false;  // bending modes beyond the 4th written, x and y
  bool words_ = false;
  Trajectory trajectory_;
  uint64_t rows_ = 0;
  std::chrono::steady_clock::time_point start_;
  lcm::CounterSample last_counters_;
};

// --realtime: the simulated time never runs ahead of the wall clock (checked every millisecond
// of simulated time). A run slower than real time is not slowed further: once kMeasureS of
// simulated time has run, the pacer measures the factor it reached (simulated s / wall s) and,
// below kKeepUp, says so once on stderr with the options that make the bench faster.
class RealtimePacer final : public Extension {
 public:
  static constexpr double kMeasureS = 0.25;  // s of simulated time before the factor is judged
  static constexpr double kKeepUp = 0.95;    // a factor below this cannot follow the wall clock
  explicit RealtimePacer(std::FILE* warn = stderr) : warn_(warn) {}
  unsigned events() const override { return kSample; }
  void on_start(const Scheduler& s) override;
  void on_sample(const Scheduler& s, const SampleEvent& e) override;
  // The factor measured after kMeasureS (NaN before, or in a shorter run).
  double measured_factor() const { return factor_; }

 private:
  std::FILE* warn_;
  std::chrono::steady_clock::time_point start_;
  double start_sim_s_ = 0.0;
  double factor_ = std::numeric_limits<double>::quiet_NaN();
};

// A progress bar on stderr, redrawn at most 10 times a second; only when stderr is a terminal
// (the caller checks isatty) so logs and pipes get no control characters.
class ProgressBar final : public Extension {
 public:
  explicit ProgressBar(std::string label) : label_(std::move(label)) {}
  unsigned events() const override { return kSample; }
  void on_start(const Scheduler& s) override;
  void on_sample(const Scheduler& s, const SampleEvent& e) override;
  void on_finish(const Scheduler& s) override;

 private:
  void draw(const Scheduler& s, double fraction);
  std::string label_;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

// SIGINT: the handler calls request_interrupt(); this extension then stops the run at the next
// sample, so the report, CSV and LCM log are completed rather than cut off.
void request_interrupt();          // async-signal-safe
bool interrupt_requested();

class InterruptCheck final : public Extension {
 public:
  unsigned events() const override { return kSample; }
  void on_sample(const Scheduler& s, const SampleEvent& e) override;
};

}  // namespace amb::bench
