// The lock-step scheduler of the HIL bench: one loop owns the 100 MHz clock, the plant and the
// controller in the loop, and calls registered extensions (recorder, metrics, LCM publisher,
// pacing, progress, checkers) at the events they asked for (docs/architecture.md).
//
// Like OpenTitan's hw/dv/verilator simulation controller, the loop is the only thing that knows
// both the controller and the plant; everything else is an Extension. Unlike it, most extensions
// do not ask for every clock: the hot path runs the Verilated controller a whole plant step at a
// time (LoopController::run, one call per step, the Verilated clock loop inside) and only
// extensions that set Extension::kClock make the scheduler clock one edge at a time.
//
// ---- Time --------------------------------------------------------------------------------------
// One scheduler turn is one rising edge of the 100 MHz clock. Bench clock c is the edge at plant
// time c x 10 ns, exactly; clock 0 is the controller's first sample tick. The plant integrates
// fixed steps of P = plant.step_clocks() clocks (500 by default) with its inputs held over a step.
// Sample instants are the clocks k x 5000 (Ts = 50 us), a whole number of plant steps.
//
//   start:   plant at t = 0; scheduled actions of clock 0 applied; extensions' on_sample(k = 0);
//            ADC words of the plant at t = 0 and the references presented; edge 0 (tick 0) run;
//            DAC writes of edge 0 applied to the plant.
//   each step s, c0 = s P:
//     1. plant.step(): [c0, c0 + P) with the DAC words written at edges <= c0 (held).
//     2. on_plant_step extensions see the plant at c0 + P.
//     3. if c0 + P is a sample instant: actions due at it applied (reference, disturbance,
//        speed), on_sample extensions, then the plant's ADC words (its state at c0 + P) and the
//        references are presented: the controller latches them at its tick, edge c0 + P.
//     4. the controller runs edges c0 + 1 .. c0 + P. Each DAC write carries the edge it happened
//        at; the plant takes it from its next step boundary >= that edge, i.e. from c0 + P
//        (a write at edge c acts after c, as in hardware, held to the plant's step grid: the
//        plant cannot change its input inside an RK4 step). on_dac_write extensions see each.
//
// So the ADC words reach the controller at the sample instants, the DAC words reach the plant
// at the clock the controller wrote them (rounded up to the plant's step grid, at most P - 1
// clocks = 4.99 us later at the default step; the measured ADC-to-DAC latency is reported in
// clocks as the HDL counted it). Extensions are called in the order they were added.
//
// Cost: per plant step one virtual call into the controller (HDL: advance(P) inside the
// wrapper), one plant step, and the plant-step extensions; per sample the sample extensions;
// nothing allocates in the loop (the DAC-write buffer is reserved up front).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "amb_contract.h"
#include "plant/plant.h"

namespace amb::bench {

inline constexpr uint64_t kClockHz = contract::kClockHz;            // FPGA clock (100 MHz)
inline constexpr uint64_t kSampleClocks = contract::kSampleClocks;  // Ts = 50 us
inline constexpr int kAxes = contract::kAxes;

inline double seconds_of_clock(uint64_t clock) { return static_cast<double>(clock) / static_cast<double>(kClockHz); }
// The first sample instant at or after time t (s >= 0).
uint64_t sample_clock_at_or_after(double t_s);

// One DAC register write: bearing axis `channel` got `pu` (HDL: the Q22 `word`) at edge `clock`.
struct DacWrite {
  uint64_t clock = 0;
  uint64_t tick_clock = 0;  // the tick of the sample that wrote it
  int channel = 0;
  int64_t word = 0;         // 24-bit Q1.22 (the float controller: its value rounded to Q22, for reports)
  double pu = 0.0;          // pu of the maximum control current
};

// The controller's counters (HDL: as the hardware counted them; float: samples and the latency used).
struct LoopCounters {
  uint64_t samples = 0;              // sample ticks taken
  uint64_t overruns = 0;             // ticks dropped because the previous sample still ran
  uint64_t mac_saturations = 0;      // saturated MAC write-backs
  uint64_t interp_saturations = 0;   // saturated interpolator outputs (compensation)
  uint64_t interp_clamps = 0;        // interpolator inputs clamped to the table
  uint64_t dac_missing = 0;          // samples that ended without writing every DAC register
  int compute_clocks_last = 0, compute_clocks_max = 0;   // tick to end of the sample's work
  int adc_to_dac_clocks_last = 0, adc_to_dac_clocks_max = 0, adc_to_dac_clocks_min = 0;
  uint64_t evaluations = 0;          // clock edges actually evaluated (HDL; < clocks with skip_idle)
};

// The controller in the loop: the Verilated HDL (hdl_loop.h) or the float reference
// (float_loop.h). The scheduler calls it once per plant step, never per clock unless an
// extension asked for clocks.
class LoopController {
 public:
  virtual ~LoopController() = default;
  virtual std::string implementation() const = 0;   // "hdl" | "float"
  virtual std::string variant() const = 0;          // controller.json variant
  virtual bool compensation() const = 0;            // inverse nonlinearity on
  // true: DAC words go through the plant's DAC (set_current_reference_words); false: the pu
  // values go in as amperes without the DAC quantisation (set_current_reference_a).
  virtual bool quantised_dac() const = 0;
  // Inputs latched at the next tick edge.
  virtual void set_adc_words(const plant::Words& words) = 0;
  virtual void set_reference_pu(int axis, double pu) = 0;
  // Start the sample timer: the next edge run is the first tick (bench clock 0).
  virtual void enable() = 0;
  // Run the next `clocks` edges; append each DAC write (with its bench clock) to `writes`.
  virtual void run(uint64_t clocks, std::vector<DacWrite>& writes) = 0;
  virtual LoopCounters counters() const = 0;
};

// A current added at the plant input on top of the controller's DAC values (bench/sweep.h): the
// excitation of sample k for channel j rides on that channel's DAC write of sample k, so it reaches
// the plant at the same clock, through the same delay, as the controller's own current.
class ExcitationSource {
 public:
  virtual ~ExcitationSource() = default;
  // Amperes for DAC channel `channel` in sample `sample` (bench clock sample x 5000).
  virtual double current_a(int channel, uint64_t sample) const = 0;
};

class Scheduler;

// Where the wall time of Scheduler::run went (enable_timing; for the speed benchmark).
// Two steady_clock reads per plant step and per controller call, nothing when off.
struct SchedulerTiming {
  double total_s = 0.0;        // the whole of run()
  double plant_s = 0.0;        // inside plant.step()
  double controller_s = 0.0;   // inside LoopController::run (the Verilated model, HDL)
  uint64_t plant_steps = 0;
};

// What an extension sees at a sample instant.
struct SampleEvent {
  uint64_t clock = 0;     // the tick edge (a multiple of 5000)
  uint64_t sample = 0;    // k = clock / 5000
  double time_s = 0.0;
};

class Extension {
 public:
  enum Events : unsigned {
    kClock = 1u << 0,      // every edge (makes the scheduler clock one edge at a time: slow)
    kPlantStep = 1u << 1,  // after every plant step
    kSample = 1u << 2,     // at every sample instant, before the ADC words are presented
    kDacWrite = 1u << 3,   // at every DAC register write
  };
  virtual ~Extension() = default;
  virtual unsigned events() const = 0;
  virtual void on_start(const Scheduler&) {}
  virtual void on_clock(const Scheduler&, uint64_t /*clock*/) {}
  virtual void on_plant_step(const Scheduler&) {}
  virtual void on_sample(const Scheduler&, const SampleEvent&) {}
  virtual void on_dac_write(const Scheduler&, const DacWrite&) {}
  // At the end of the run (also after a stop request); the last chance to flush.
  virtual void on_finish(const Scheduler&) {}
};

// Something scheduled at a sample instant.
struct Action {
  enum class Kind { kReference, kDisturbance, kSpeed };
  uint64_t clock = 0;
  Kind kind = Kind::kReference;
  int axis = 0;            // reference: sensor axis 0..3
  double value = 0.0;      // reference pu | disturbance x N | speed rpm
  double value_y = 0.0;    // disturbance y N
};

class Scheduler {
 public:
  // The scheduler uses (does not own) the plant, its model and the controller; the plant must be
  // at t = 0.
  Scheduler(const plant::PlantModel& model, plant::Plant& plant, LoopController& controller);

  // Extensions are called in the order added; the scheduler does not own them.
  void add(Extension& extension);

  // Actions take effect at the first sample instant at or after `time_s` (references: latched
  // by the controller at that tick; disturbance and speed: held by the plant from that instant).
  void schedule_reference(double time_s, int axis, double pu);
  void schedule_disturbance(double time_s, double force_x_n, double force_y_n);
  void schedule_speed(double time_s, double speed_rpm);
  // A linear speed ramp (run-up): at every sample instant k up to the one at or after `end_time_s`
  // the plant's speed is set to start + (end - start) * t_k / t_end (t_k = k Ts; then held at
  // `end_rpm`), before that instant's scheduled actions, so a speed action still overrides it. A
  // staircase with one tread a sample: the plant holds the speed over its steps, as every input.
  void schedule_speed_ramp(double start_rpm, double end_rpm, double end_time_s);
  bool has_speed_ramp() const { return ramp_end_clock_ > 0; }
  // Sum `source` into the plant input with every DAC write from now on (not owned; null: none).
  void set_excitation(const ExcitationSource* source) { excitation_ = source; }

  // Run until bench clock `clocks` (rounded up to a whole plant step), or until an extension
  // calls request_stop(). Call once.
  void run(uint64_t clocks);
  void request_stop(const std::string& reason) const;

  // ---- state for extensions
  const plant::Plant& plant() const { return plant_; }
  const LoopController& controller() const { return controller_; }
  const plant::PlantModel& model() const { return model_; }
  uint64_t clock() const { return plant_clock_; }        // plant time in clocks (10 ns)
  double time_s() const { return seconds_of_clock(plant_clock_); }
  uint64_t sample() const { return plant_clock_ / kSampleClocks; }
  uint64_t edges() const { return next_edge_; }          // controller edges run so far
  const std::array<double, kAxes>& reference_pu() const { return reference_pu_; }
  double disturbance_x_n() const { return disturbance_x_n_; }
  double disturbance_y_n() const { return disturbance_y_n_; }
  // The DAC values the plant holds now (pu), as written by the controller.
  const std::array<double, kAxes>& dac_pu() const { return dac_pu_; }
  const plant::Words& dac_words() const { return dac_words_; }  // the same as Q22 words
  const LoopCounters& counters() const { return counters_; }  // refreshed at every sample instant
  // Largest wait of a DAC write for the plant's step boundary (clocks; < the plant step).
  uint64_t dac_hold_clocks_max() const { return dac_hold_max_; }
  bool stopped() const { return !stop_reason_.empty(); }
  const std::string& stop_reason() const { return stop_reason_; }
  uint64_t planned_clocks() const { return planned_clocks_; }
  // Measure where run()'s wall time goes (call before run()).
  void enable_timing(bool on) { timing_on_ = on; }
  const SchedulerTiming& timing() const { return timing_; }

 private:
  void apply_actions(uint64_t clock);
  void sample_instant(uint64_t clock);
  void run_edges(uint64_t clocks);
  void apply_dac_writes();

  const plant::PlantModel& model_;
  plant::Plant& plant_;
  LoopController& controller_;
  std::vector<Extension*> clock_ext_, step_ext_, sample_ext_, dac_ext_, all_ext_;
  std::vector<Action> actions_;
  size_t next_action_ = 0;
  std::vector<DacWrite> writes_;
  uint64_t plant_clock_ = 0, next_edge_ = 0, planned_clocks_ = 0, dac_hold_max_ = 0;
  std::array<double, kAxes> reference_pu_{};
  std::array<double, kAxes> dac_pu_{};
  plant::Words dac_words_{};
  const ExcitationSource* excitation_ = nullptr;
  std::array<double, kAxes> excitation_a_{};
  double disturbance_x_n_ = 0.0, disturbance_y_n_ = 0.0;
  double ramp_start_rpm_ = 0.0, ramp_end_rpm_ = 0.0;
  uint64_t ramp_end_clock_ = 0;   // 0: no ramp
  LoopCounters counters_;
  mutable std::string stop_reason_;
  bool ran_ = false;
  bool timing_on_ = false;
  SchedulerTiming timing_;
};

}  // namespace amb::bench
