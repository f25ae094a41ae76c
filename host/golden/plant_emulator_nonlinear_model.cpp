#include "golden/plant_emulator_nonlinear_model.h"

#include <stdexcept>

#include "golden/fixed_point.h"

namespace amb::golden {

namespace {
constexpr int kOutputs = 12;  // x_m (4), i_m (4), x_b (4)
int64_t sat_add(int64_t a, int64_t b) { return fx::saturate(a + b, fx::kVariableBits); }
}  // namespace

PlantEmulatorNonlinearModel::PlantEmulatorNonlinearModel(const std::string& dir, const EmulatorFormats& formats,
                                                         int lanes)
    : f_(formats),
      engine_(MacLayout{lanes, contract::kPlantProgramDepth, contract::kIndexBits, 1}),
      table_(BilinearModel::load(dir + "/table")),
      line_(static_cast<size_t>(formats.delay)),
      outputs_(kOutputs, 0) {
  if (f_.delay < 1) throw std::invalid_argument("PlantEmulatorNonlinearModel: the delay must be >= 1 update");
  for (int lane = 0; lane < lanes; ++lane)
    engine_.load_program_memh(lane, dir + "/lanes" + std::to_string(lanes) + "/prog_lane" + std::to_string(lane) + ".memh");
  for (int s = 0; s < kStreams; ++s) rng_[static_cast<size_t>(s)] = static_cast<uint32_t>(s + 1);
}

void PlantEmulatorNonlinearModel::load_seed(uint32_t seed) {
  for (int s = 0; s < kStreams; ++s) {
    const uint32_t v = seed ^ (0x9E3779B9u * static_cast<uint32_t>(s + 1));
    rng_[static_cast<size_t>(s)] = v == 0 ? 1u : v;
  }
}

int64_t PlantEmulatorNonlinearModel::convert(int64_t word, int bits, int shift, bool* clipped) {
  int64_t code = fx::round_shift(fx::sign_extend(fx::to_word(word, fx::kVariableBits), fx::kVariableBits), shift);
  code = fx::saturate(code, bits, clipped);
  return code * (int64_t{1} << shift);
}

int64_t PlantEmulatorNonlinearModel::reference(int64_t dac_word, int64_t excitation_word, int bits, int shift,
                                               bool* clipped) {
  const int64_t dac = fx::sign_extend(fx::to_word(dac_word, fx::kVariableBits), fx::kVariableBits) >> shift;
  const int64_t exc = fx::sign_extend(fx::to_word(excitation_word, fx::kVariableBits), fx::kVariableBits) >> shift;
  return fx::saturate(dac + exc, bits, clipped) * (int64_t{1} << shift);
}

uint32_t PlantEmulatorNonlinearModel::xorshift(uint32_t x) {
  x ^= x << 13;
  x ^= x >> 17;
  x ^= x << 5;
  return x;
}

int64_t PlantEmulatorNonlinearModel::noise_word(uint32_t x, int64_t scale) {
  const int64_t centred = static_cast<int64_t>((x & 0xFF) + ((x >> 8) & 0xFF) + ((x >> 16) & 0xFF) + (x >> 24)) - 510;
  return fx::saturate((centred * scale + 32768) >> 16, fx::kVariableBits);
}

void PlantEmulatorNonlinearModel::update(const EmulatorInputs& in) {
  // DAC, + excitation (saturated), into the delay line; a channel clipped in either step counts once
  std::array<int64_t, 4> ic = line_.back();
  for (size_t d = line_.size() - 1; d > 0; --d) line_[d] = line_[d - 1];
  for (size_t j = 0; j < 4; ++j) {
    bool dac_clipped = false, sum_clipped = false;
    const int64_t dac = convert(in.dac[j], f_.dac_bits, f_.dac_shift, &dac_clipped);
    line_[0][j] = reference(dac, in.excitation[j], f_.dac_bits, f_.dac_shift, &sum_clipped);
    dac_clips_ += dac_clipped || sum_clipped;
  }
  // noise
  if (in.noise) {
    for (size_t s = 0; s < 4; ++s) {
      rng_[s] = xorshift(rng_[s]);
      meas_[s] = noise_word(rng_[s], f_.meas_scale);
    }
    if (hold_ == 0) {
      for (size_t s = 0; s < 4; ++s) {
        rng_[4 + s] = xorshift(rng_[4 + s]);
        proc_[s] = noise_word(rng_[4 + s], f_.proc_scale);
      }
    }
    hold_ = hold_ == f_.process_hold - 1 ? 0 : hold_ + 1;
  } else {
    meas_.fill(0);
    proc_.fill(0);
  }
  // inputs: i_c, f, r (+ process noise)
  for (int j = 0; j < 4; ++j) engine_.set_input(j, ic[static_cast<size_t>(j)]);
  engine_.set_input(4, fx::sign_extend(fx::to_word(in.disturbance[0], 24), 24));
  engine_.set_input(5, fx::sign_extend(fx::to_word(in.disturbance[1], 24), 24));
  for (int j = 0; j < 4; ++j) engine_.set_input(6 + j, sat_add(r_held_[static_cast<size_t>(j)], proc_[static_cast<size_t>(j)]));
  const MacRunResult run = engine_.run();
  for (const MacOutputWrite& w : run.output_writes)
    if (w.index >= 0 && w.index < kOutputs) outputs_[static_cast<size_t>(w.index)] = w.word;
  for (size_t j = 0; j < 4; ++j) {
    bool clipped = false;
    adc_[j] = convert(sat_add(outputs_[j], meas_[j]), f_.adc_bits, f_.adc_shift, &clipped);
    adc_clips_ += clipped;
  }
  for (size_t j = 0; j < 4; ++j) {
    const InterpResult r = table_.evaluate(outputs_[8 + j], outputs_[4 + j]);
    r_held_[j] = r.current;
    clamps_ += r.clamped;
  }
}

}  // namespace amb::golden
