// Golden model of hdl/plant_emulator_nonlinear.sv (docs/plant_emulator.md): the integer steps of one
// update, bit for bit, on the same files (build/model/plant_emulator_nonlinear/): the DAC and its
// delay line, the noise generators, the 4-lane MAC engine (MacEngineModel), the ADC, and the
// forward force table (BilinearModel). Values only: the HDL's clock counts are the HDL's.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "golden/interp_model.h"
#include "golden/mac_engine_model.h"

namespace amb::golden {

// The HDL parameters of plant_emulator_nonlinear (emulator.json: adc, dac, noise,
// modulation_delay_updates).
struct EmulatorFormats {
  int delay = 5;
  int dac_bits = 16, dac_shift = 7;
  int adc_bits = 12, adc_shift = 11;
  int64_t meas_scale = 3719579, proc_scale = 9298948;
  int process_hold = 10;
};

struct EmulatorInputs {
  std::array<int64_t, 4> dac{};          // current-reference words (Q1.22)
  std::array<int64_t, 4> excitation{};   // added at the amplifiers' input, DAC grid words (low DAC_SHIFT bits unread)
  std::array<int64_t, 2> disturbance{};  // force at bearing A, x and y (Q1.22 pu)
  bool noise = false;
};

class PlantEmulatorNonlinearModel {
 public:
  static constexpr int kAxes = 4;
  static constexpr int kStreams = 8;
  // dir: build/model/plant_emulator_nonlinear (lanes4/prog_lane*.memh, table/*.memh)
  PlantEmulatorNonlinearModel(const std::string& dir, const EmulatorFormats& formats, int lanes = 4);

  // seed_load_i: every stream's state = seed ^ (0x9E3779B9 (s + 1)) (1 when that is 0).
  void load_seed(uint32_t seed);
  void update(const EmulatorInputs& in);

  const std::array<int64_t, 4>& adc() const { return adc_; }
  const std::vector<int64_t>& outputs() const { return outputs_; }  // y of the last update (12)
  const std::array<int64_t, 4>& remainder() const { return r_held_; }
  MacEngineModel& engine() { return engine_; }
  uint32_t dac_clips() const { return dac_clips_; }  // channels whose DAC code or sum with the excitation clipped
  uint32_t adc_clips() const { return adc_clips_; }
  uint32_t table_clamps() const { return clamps_; }

  // The converter step: nearest code at 2^shift (halves up), clipped to `bits`, as a word.
  static int64_t convert(int64_t word, int bits, int shift, bool* clipped);
  // The amplifiers' reference: the DAC word's code + the excitation word's code (word >> shift,
  // floor), saturated to `bits` (*clipped), as a word.
  static int64_t reference(int64_t dac_word, int64_t excitation_word, int bits, int shift, bool* clipped);
  static uint32_t xorshift(uint32_t x);
  static int64_t noise_word(uint32_t x, int64_t scale);

 private:
  EmulatorFormats f_;
  MacEngineModel engine_;
  BilinearModel table_;
  std::vector<std::array<int64_t, 4>> line_;   // delay line, [0] newest
  std::array<int64_t, 4> adc_{}, r_held_{}, meas_{}, proc_{};
  std::vector<int64_t> outputs_;
  std::array<uint32_t, kStreams> rng_{};
  int hold_ = 0;
  uint32_t dac_clips_ = 0, adc_clips_ = 0, clamps_ = 0;
};

}  // namespace amb::golden
