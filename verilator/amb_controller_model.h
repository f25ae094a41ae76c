// Thin C++ wrapper of the Verilated amb_controller (hdl/amb_controller.sv): ADC words and
// references in, DAC words out, counters, glitch-free program swaps through the engine's second
// BRAM port (double-buffered program banks), optional FST trace. It owns the clock (one clock = rising then falling edge, 10 ns of
// simulated time), the VerilatedContext (unique_ptr; final() is always called) and hides eval().
//
// Clocking: step() advances ONE clock, so a bench can run the controller in lock-step with a
// plant; advance(n) runs n clocks, evaluating every one; advance_fast(n) runs n clocks too, but jumps
// over the controller's idle clocks (quiescent_o, the HDL's skip input): bit for bit the same
// DAC words at the same clocks, far fewer evaluations. Inputs set between calls are seen from
// the next rising edge on.
//
// Events: every DAC register write and every finished sample can be reported to a callback,
// with the clock of the edge (clocks since construction) and of the sample's tick edge.
//
// Per-unit values are 24-bit Q1.22 words (kLsb = 2^-22 pu); setters that take doubles round to
// the nearest word and throw std::out_of_range outside [-2, 2) (never silently clipped; the
// conversion is golden/fixed_point.h's).
//
// Programs come in memory (model::ControllerProgram, read by host/model from gen's image
// folders): the wrapper knows nothing of gen's file formats.
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "amb_contract.h"
#include "golden/fixed_point.h"
#include "model/program_image.h"

namespace amb::verilated {

enum class Interpolator { kSumOfAreas, kQuadratic };

// A DAC register write: channel j (bearing axis j) got `word` at rising edge `clock`, in the
// sample that started at edge `tick_clock` (offset = clock - tick_clock).
struct ControllerDacWrite {
  uint64_t clock = 0;
  uint64_t tick_clock = 0;
  int channel = 0;
  int64_t word = 0;
  int offset() const { return static_cast<int>(clock - tick_clock); }
};

// The counters the HDL latched at the end edge of a sample (see hdl/amb_controller.sv).
struct ControllerSampleReport {
  uint64_t tick_clock = 0;   // rising edge of the sample's tick
  uint64_t end_clock = 0;    // rising edge at which its work ended
  uint32_t sample = 0;       // samples started up to and including this one
  int compute_clocks = 0;    // end - tick: input load + MAC program + interpolation
  int adc_to_dac_clocks = 0; // last DAC write - tick
  int mac_clocks = 0;        // the engine's run
  int program_bank = 0;      // the program bank the sample ran on (active at its tick edge)
};

// Counters since reset, as the host reads them.
struct ControllerCounters {
  uint32_t samples = 0;
  uint32_t overruns = 0;
  uint32_t mac_saturations = 0;
  uint32_t interp_saturations = 0;
  uint32_t interp_clamps = 0;
  uint32_t dac_missing = 0;
  bool conflict = false;
  int compute_clocks = 0;    // of the last finished sample
  int adc_to_dac_clocks = 0;
  int mac_clocks = 0;
  uint32_t bank_swaps = 0;   // program bank swaps since reset
  int active_bank = 0;       // the program bank the controller runs from
  bool swap_pending = false; // a swap request waits for a sample boundary
};

class AmbControllerModel {
 public:
  static constexpr double kLsb = fx::kLsbPu;
  static constexpr int kAxes = contract::kAxes;
  static constexpr int kLanes = 1;           // LANES of the default Verilated builds
  // Lane counts with a Verilated build (Options::lanes): 1 for both interpolators; 4 for the sum of
  // areas only (the speed build: the busy part of a sample is ~4x shorter; a quadratic
  // 4-lane build would add another model compile for every build of the tree).
  static bool has_build(Interpolator interpolator, int lanes);
  static constexpr int kSampleClocks = static_cast<int>(contract::kSampleClocks);  // SAMPLE_CLOCKS

  struct Options {
    Interpolator interpolator = Interpolator::kSumOfAreas;
    // true: the closed chip hdl/hil_top.sv (this controller, 1 lane, sum of areas, with the nonlinear
    // plant emulator behind its DAC and ADC); the emulator_* calls below need it.
    bool emulator = false;
    std::string emulator_table_dir;  // non-empty: the emulator's forward table from this folder (its program: through its port)
    std::string fst_path;   // non-empty: trace every clock to this FST file
    std::string table_dir;  // non-empty: read the interpolator tables from <table_dir>/{bilinear,quadratic}
    int lanes = kLanes;     // MAC lanes of the Verilated build (has_build); programs for as many lanes
  };

  AmbControllerModel();
  explicit AmbControllerModel(const Options& options);
  ~AmbControllerModel();
  AmbControllerModel(const AmbControllerModel&) = delete;
  AmbControllerModel& operator=(const AmbControllerModel&) = delete;

  Interpolator interpolator() const { return options_.interpolator; }
  int lanes() const { return options_.lanes; }
  // Words of one program bank in each lane (PROG_DEPTH of the build): the lanes share the
  // contract's bank (config/hardware.toml mac_engine.controller_program_depth), 4096 / lanes().
  int prog_depth() const { return contract::controller_lane_depth(options_.lanes); }

  // Reset pulse: FSMs, counters, DAC registers to their power-up values (a pending swap request
  // is dropped); the program and the variable RAMs are kept (clear_states() zeroes the states),
  // and so is the active program bank: the HDL's reset selects bank 0, so when bank 1 was active
  // the wrapper requests a swap with the reset's last clock (bank_swap_count() is then 1).
  void reset();

  // ---- program: two banks a lane, swapped glitch-free (hdl/amb_controller.sv, Host access) ---
  // Every lane's program RAM holds an ACTIVE bank, which the controller runs from, and a SHADOW
  // bank, which the host port (the BRAM's second port) reads and writes; prog_depth() words each.
  // To change the coefficient set at run time (variant swap, gain scheduling over speed):
  //   1. write the new set into the shadow: load_program_shadow(program) or write_shadow_word(...),
  //      one word a clock, at any time, also while samples run (they keep using the active bank);
  //   2. request_swap(): the banks exchange at the next sample boundary, i.e. at once when no
  //      sample is in progress, else at the end edge of the running sample. A request that rides
  //      on a tick edge (or comes before it) takes effect from that sample on; one during a
  //      sample's work from the next sample on. No sample ever mixes two sets;
  //   3. wait for !swap_pending() (e.g. clock on, or watch bank_swap_count()) before writing the
  //      next set: after the swap the shadow holds the set that was active before (not a copy of
  //      the new one), and writes made while the request is pending still go into the new set.
  // active_bank() and the counters show the bank; on_sample_done reports the bank each sample ran
  // on (ControllerSampleReport::program_bank).
  //
  // load_program(program): the start-up load: writes every word into the shadow (prog_depth()
  // clocks a lane) and requests the swap with the last word, so while disabled the image is active
  // when it returns (no extra clock); while enabled it becomes active at the next sample boundary,
  // as above. Then clears the states (clear_states = true; needs the controller idle). Both loaders
  // throw std::invalid_argument for an image of another build (lane count, depth), before the
  // first word is written.
  void load_program(const model::ControllerProgram& program, bool clear_states = true);
  const model::ControllerProgram& program() const { return program_; }  // of the last load_program
  // The shadow only (no swap).
  void load_program_shadow(const model::ControllerProgram& program);
  void write_shadow_word(int lane, int address, uint64_t word);  // one clock
  uint64_t read_shadow_word(int lane, int address);              // one clock (registered read)
  // A one-clock prog_swap_i pulse on the next rising edge, whichever call clocks it (step,
  // advance, a shadow write: a word written at that edge belongs to the new set). No clock here.
  void request_swap();
  int active_bank() const;               // 0 or 1 (0 after construction and reset)
  bool swap_pending() const;             // requested and not yet done
  uint32_t bank_swap_count() const;      // swaps since reset

  // ---- states (variable port; only while no sample is in progress) ------------------------
  void clear_states();                   // x[k] = 0 for every state address
  int64_t state_word(int i);             // x[k] of the last finished sample
  void set_state_word(int i, int64_t word);
  // y[k] of the last finished sample as the engine wrote it (output i: i_c, or F_r then x_b).
  int64_t output_word(int i);

  // ---- inputs (latched by the HDL at the next tick) --------------------------------------
  void set_enable(bool on);              // sample timer runs; the first tick is the next edge
  void set_compensation(bool on);        // inverse nonlinearity (outputs F_r, x_b -> current)
  void set_adc_word(int channel, int64_t word);
  void set_adc(int channel, double pu) { set_adc_word(channel, to_word(pu)); }
  void set_reference_word(int channel, int64_t word);
  void set_reference(int channel, double pu) { set_reference_word(channel, to_word(pu)); }

  // ---- outputs ------------------------------------------------------------------------------
  int64_t dac_word(int channel) const;
  double dac(int channel) const { return static_cast<double>(dac_word(channel)) * kLsb; }
  ControllerCounters counters() const;
  bool quiescent() const;
  int sample_timer() const;

  // ---- clocking -----------------------------------------------------------------------------
  void step() { advance(1); }
  void advance(uint64_t clocks);
  void advance_fast(uint64_t clocks);
  // Clock until the sample in progress has ended (quiescent), at most max_clocks; returns the
  // clocks run. Throws std::runtime_error if it does not end in time.
  uint64_t finish_sample(uint64_t max_clocks = 1 << 16);
  uint64_t clocks() const;               // rising edges since construction
  uint64_t evaluations() const;          // rising edges actually evaluated (advance_fast skips)

  // ---- hil_top builds (Options::emulator): the emulator behind the controller's DAC and ADC --
  // (std::logic_error on another build). Inputs take effect at the next edge, like set_adc_word.
  bool emulator() const { return options_.emulator; }
  void set_external_adc(bool on);                       // 1: the ADC words of set_adc_word, not the emulator's
  void set_emulator_disturbance_word(int axis, int64_t word);  // force at bearing A, axis 0 x, 1 y (Q1.22 pu)
  // A current added to DAC channel `channel` at the amplifiers' input (hdl/hil_top.sv excitation_i):
  // a word of the DAC's format, the code x 2^DAC_SHIFT (the bits below are not read); 0 = none.
  // The emulator takes it with the DAC word at its next update edge.
  void set_emulator_excitation_word(int channel, int64_t word);
  void set_emulator_noise(bool on);
  void load_emulator_seed(uint32_t seed);               // one clock
  void write_emulator_program_word(int lane, int address, uint64_t word);  // one clock, any time
  // State i of the emulator's engine (its variable port, one clock): only between its updates
  // (std::logic_error while it runs one), e.g. the unbalance states of a program at speed.
  void set_emulator_state_word(int i, int64_t word);
  // The emulator's engine outputs as its output strobe last gave them (index as its program.json).
  int64_t emulator_output_word(int index) const;
  int64_t emulator_adc_word(int channel) const;         // the emulator's ADC register (emu_adc_o)
  uint64_t emulator_updates() const;                    // updates finished since construction
  struct EmulatorCounters {
    uint32_t dac_clips = 0, adc_clips = 0, table_clamps = 0, mac_saturations = 0;
    int update_clocks = 0;                              // of the last update
    bool conflict = false;
  };
  EmulatorCounters emulator_counters() const;

  void on_dac_write(std::function<void(const ControllerDacWrite&)> listener);
  void on_sample_done(std::function<void(const ControllerSampleReport&)> listener);

  static int64_t to_word(double pu);     // nearest word; std::out_of_range outside [-2, 2)

  struct Core;  // the Verilated model behind (one per interpolator build)

 private:
  void require_idle(const char* what) const;
  void load_image(const model::ControllerProgram& program, bool swap_with_last_word);

  Options options_;
  std::unique_ptr<Core> core_;
  model::ControllerProgram program_;
};

}  // namespace amb::verilated
