// Golden model of hdl/amb_controller.sv: the controller sample by sample, bit-exact in values
// (DAC words, saturations, clamps) and in timing (the clock offset of every DAC write from the
// tick, compute and ADC-to-DAC clocks). It composes the golden MAC engine (mac_engine_model.h)
// and the golden interpolators (interp_model.h) with the controller's own sequencing:
//
//   offset 0        tick: ADC words and references latched
//   1 .. 8          the 8 input words written, the engine started at offset 8 (kEngineStart)
//   8 + e + 1       compensation off: DAC o written for each output row o < 4 the engine writes
//                   at its edge e
//                   compensation on: word registered; axis j selected (lowest ready axis first)
//                   once F_r[j] (output j) and x_b[j] (output 4 + j) are both in, its words put in
//                   the request stage (empty, or taken in that clock), the stage taken by the
//                   interpolator as it accepts; DAC j written one clock after the result
//   8 + c + 1       the engine's done seen (c = its run clocks)
//   end             the later of that and the last DAC write; compute_clocks = end
//
// The interpolators' acceptance and latency are those of hdl/interp_bilinear.sv (a request may
// not follow another by 1 or 3 clocks; result registered 5 clocks after the accept) and
// hdl/interp_quadratic.sv (one request in the schedule at a time; result 7 clocks after the
// accept, the next accept at that same edge).
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "amb_contract.h"
#include "golden/mac_engine_model.h"

namespace amb::golden {

enum class ControllerInterpolator { kSumOfAreas, kQuadratic };

// One interpolation: current i_c(F_r, x_b) as the HDL computes it (24-bit Q1.22 words).
struct InterpolatedCurrent {
  int64_t current = 0;
  bool clamped = false;    // position or force outside the table
  bool saturated = false;  // limited to +-1 pu
};
using InterpolationFunction = std::function<InterpolatedCurrent(int64_t position, int64_t force)>;

// The golden interpolator of `method` over the tables in `table_dir` (= build/model/interp:
// <table_dir>/bilinear or <table_dir>/quadratic, as gen/interp_tables.py writes them).
InterpolationFunction make_interpolation(ControllerInterpolator method, const std::string& table_dir);

struct ControllerDacEvent {
  int offset;     // rising edge after the tick edge
  int channel;    // bearing axis 0..3
  int64_t word;   // 24-bit signed
};

struct ControllerSampleResult {
  std::vector<ControllerDacEvent> dac_writes;  // in time order
  int compute_clocks = 0;      // compute_clocks_o
  int adc_to_dac_clocks = 0;   // adc_to_dac_clocks_o
  int mac_clocks = 0;          // mac_clocks_o
  int mac_saturations = 0;
  int interp_saturations = 0;
  int interp_clamps = 0;
  bool dac_missing = false;    // a DAC channel was not written in this sample
  bool conflict = false;
};

class ControllerModel {
 public:
  static constexpr int kAxes = contract::kAxes;
  static constexpr int kInputs = 2 * kAxes;                    // x_m (4), x_ref (4)
  static constexpr int kEngineStart = contract::kLoadClocks;  // the engine starts at this edge after the tick
  static constexpr int kBilinearLatency = 8;    // accept -> result registered (hdl/interp_bilinear.sv)
  static constexpr int kQuadraticLatency = 9;   // (hdl/interp_quadratic.sv)

  // interpolation may be empty when the compensation is never switched on.
  ControllerModel(MacLayout layout, ControllerInterpolator method, InterpolationFunction interpolation);

  const MacLayout& layout() const { return engine_.layout(); }
  ControllerInterpolator method() const { return method_; }

  // ---- program banks (the layout's prog_banks = 2, as hdl/amb_controller.sv) ------------------
  // The model is sample-atomic: between two step() calls it is always at a sample boundary, so a
  // swap request there is done at once. In HDL time: a request at or before the tick edge of
  // sample k is in effect from sample k on; one during sample k's work (after its tick edge,
  // before its end edge) waits for the end edge: call request_swap() after step() of sample k.
  // Shadow writes may come at any time; a write at the edge of the swap belongs to the new set.
  //
  // Program images as gen/controller_programs.py writes them (<dir>/prog_lane<n>.memh).
  // load_program_dir: start-up load, the shadow then a swap (the image becomes active).
  void load_program_dir(const std::string& image_dir);
  void load_program_shadow_dir(const std::string& image_dir);
  void load_program_shadow(int lane, const std::vector<uint64_t>& words) { engine_.load_program(lane, words); }
  void write_shadow_word(int lane, int address, uint64_t word) { engine_.write_program_word(lane, address, word); }
  uint64_t shadow_word(int lane, int address) const { return engine_.program_word(lane, address); }
  uint64_t active_word(int lane, int address) const { return engine_.active_program_word(lane, address); }
  void request_swap();
  int active_bank() const { return engine_.active_bank(); }
  uint32_t bank_swap_count() const { return engine_.swap_count(); }
  void clear_states();
  int64_t state(int i) const { return engine_.state(i); }
  void set_state(int i, int64_t word) { engine_.set_state(i, word); }

  void set_compensation(bool on) { compensation_ = on; }
  bool compensation() const { return compensation_; }

  // One sample: the words latched at the tick.
  ControllerSampleResult step(const std::array<int64_t, kAxes>& adc, const std::array<int64_t, kAxes>& x_ref);

  const std::array<int64_t, kAxes>& dac() const { return dac_; }
  // Counters since construction (the HDL's since reset).
  uint32_t mac_saturation_count() const { return engine_.saturation_count(); }
  uint32_t interp_saturation_count() const { return interp_saturations_; }
  uint32_t interp_clamp_count() const { return interp_clamps_; }

 private:
  void compensate(const MacRunResult& run, ControllerSampleResult& out);

  MacEngineModel engine_;
  ControllerInterpolator method_;
  InterpolationFunction interpolation_;
  bool compensation_ = false;
  std::array<int64_t, kAxes> dac_{};
  uint32_t interp_saturations_ = 0;
  uint32_t interp_clamps_ = 0;
};

}  // namespace amb::golden
