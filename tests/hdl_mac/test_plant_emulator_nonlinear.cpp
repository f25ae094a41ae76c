// The nonlinear plant emulator (hdl/plant_emulator_nonlinear.sv, Verilated) against its golden
// model (host/golden/plant_emulator_nonlinear_model.h) on the files gen builds
// (build/model/plant_emulator_nonlinear/): every ADC word, every engine output, every state and
// every counter equal after each update, on random and corner vectors, with noise on and off.
// Also: the HDL was built with the parameters emulator.json states, and one update (state space +
// force table) fits the update period it runs at (docs/plant_emulator.md).
#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "Vplant_emulator_nonlinear.h"
#include "golden/fixed_point.h"
#include "golden/plant_emulator_nonlinear_model.h"
#include "verilated.h"

namespace {

namespace fx = amb::fx;
using amb::golden::EmulatorFormats;
using amb::golden::EmulatorInputs;
using amb::golden::PlantEmulatorNonlinearModel;

const std::string kDir = AMB_EMULATOR_NL_DIR;

nlohmann::json emulator_json() {
  std::ifstream in(kDir + "/emulator.json");
  if (!in) throw std::runtime_error(kDir + "/emulator.json: missing (build the model target)");
  return nlohmann::json::parse(in);
}

EmulatorFormats formats(const nlohmann::json& j) {
  EmulatorFormats f;
  f.delay = j.at("modulation_delay_updates").get<int>();
  f.dac_bits = j.at("dac").at("bits").get<int>();
  f.dac_shift = j.at("dac").at("shift").get<int>();
  f.adc_bits = j.at("adc").at("bits").get<int>();
  f.adc_shift = j.at("adc").at("shift").get<int>();
  f.meas_scale = j.at("noise").at("measurement_scale").get<int64_t>();
  f.proc_scale = j.at("noise").at("process_scale").get<int64_t>();
  f.process_hold = j.at("noise").at("process_hold_updates").get<int>();
  return f;
}

class Hdl {
 public:
  Hdl() : ctx_(std::make_unique<VerilatedContext>()) {
    const char* argv[] = {"emu"};   // no +emulator_table_dir: the table of the build's TABLE_DIR
    ctx_->commandArgs(1, argv);
    top_ = std::make_unique<Vplant_emulator_nonlinear>(ctx_.get(), "emu");
    top_->clk_i = 0;
    top_->update_i = 0;
    top_->seed_load_i = 0;
    top_->var_en_i = 0;
    top_->var_we_i = 0;
    top_->prog_en_i = 0;
    top_->prog_we_i = 0;
    top_->noise_en_i = 0;
    for (int j = 0; j < 4; ++j) set_word(top_->excitation_i, j, 0);
    top_->rst_ni = 0;
    top_->eval();
    tick();
    top_->rst_ni = 1;
    tick();
  }
  ~Hdl() { top_->final(); }

  void tick() {
    top_->clk_i = 1;
    top_->eval();
    if (top_->output_valid_o) outputs_[top_->output_index_o % 64] = fx::sign_extend(top_->output_word_o, 24);
    top_->clk_i = 0;
    top_->eval();
  }
  void load_seed(uint32_t seed) {
    top_->seed_i = seed;
    top_->seed_load_i = 1;
    tick();
    top_->seed_load_i = 0;
  }
  void write_variable(unsigned address, int64_t word) {
    top_->var_en_i = 1;
    top_->var_we_i = 1;
    top_->var_addr_i = address;
    top_->var_wdata_i = static_cast<uint32_t>(fx::to_word(word, 24));
    tick();
    top_->var_en_i = 0;
    top_->var_we_i = 0;
  }
  int64_t read_variable(unsigned address) {
    top_->var_en_i = 1;
    top_->var_we_i = 0;
    top_->var_addr_i = address;
    tick();
    top_->var_en_i = 0;
    tick();
    return fx::sign_extend(top_->var_rdata_o, 24);
  }
  // One update; returns its clocks (update edge to done).
  int update(const EmulatorInputs& in) {
    for (int j = 0; j < 4; ++j) set_word(top_->dac_i, j, in.dac[static_cast<size_t>(j)]);
    for (int j = 0; j < 4; ++j) set_word(top_->excitation_i, j, in.excitation[static_cast<size_t>(j)]);
    top_->disturbance_i = fx::to_word(in.disturbance[0], 24) | (fx::to_word(in.disturbance[1], 24) << 24);
    top_->noise_en_i = in.noise;
    top_->update_i = 1;
    tick();
    top_->update_i = 0;
    int clocks = 1;
    while (!top_->done_o) {
      tick();
      if (++clocks > 100000) throw std::runtime_error("the emulator never finished an update");
    }
    return static_cast<int>(top_->update_clocks_o);
  }
  int64_t adc(int j) const {
    return fx::sign_extend((static_cast<uint64_t>(top_->adc_o[(24 * j) / 32]) |
                            (static_cast<uint64_t>(top_->adc_o[((24 * j) / 32 + 1) % 3]) << 32)) >> ((24 * j) % 32), 24);
  }
  int64_t output(int i) const { return outputs_[i]; }
  Vplant_emulator_nonlinear& top() { return *top_; }

 private:
  static void set_word(VlWide<3>& wide, int j, int64_t word) {
    for (int b = 0; b < 24; ++b) {
      const int bit = 24 * j + b;
      const uint32_t mask = 1u << (bit % 32);
      if ((fx::to_word(word, 24) >> b) & 1) wide[bit / 32] |= mask;
      else wide[bit / 32] &= ~mask;
    }
  }
  std::unique_ptr<VerilatedContext> ctx_;
  std::unique_ptr<Vplant_emulator_nonlinear> top_;
  int64_t outputs_[64] = {};
};

TEST(PlantEmulatorNonlinear, BuiltWithTheParametersOfEmulatorJson) {
  const nlohmann::json j = emulator_json();
  std::ostringstream want;
  bool first = true;
  for (const auto& [key, value] : j.at("hdl_parameters").items()) {
    want << (first ? "" : ";") << "-G" << key << "=" << value.dump();
    first = false;
  }
  // AMB_EMULATOR_NL_PARAMS: the -G arguments the Verilated build was made with (CMake); the
  // order of emulator.json's keys is sorted by nlohmann, so compare as sets of arguments
  std::string built = AMB_EMULATOR_NL_PARAMS;
  auto split = [](const std::string& s) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    for (std::string item; std::getline(ss, item, ';');) out.push_back(item);
    std::sort(out.begin(), out.end());
    return out;
  };
  EXPECT_EQ(split(built), split(want.str())) << "rebuild: the configs changed the emulator's parameters";
}

// Random states (|x| < 0.4 pu), random DAC words with corners (full scale, the clip edges, the
// most negative word), random disturbances, noise switched on and off: HDL == golden after
// every update; also the update's clocks against its period. With `excitation`, the excitation
// port too: 0 in a fifth of the updates, else random words, moderate ones, and corners (either
// end of the DAC's range and of the word, one DAC LSB, words off the DAC's grid), so that sums
// saturate where the DAC alone did not.
void bit_exact_on_random_and_corner_vectors(bool excitation) {
  const nlohmann::json j = emulator_json();
  const EmulatorFormats f = formats(j);
  const int n_states = static_cast<int>(j.at("program").at("states").size());
  const int period = j.at("update_clocks").get<int>();
  PlantEmulatorNonlinearModel gold(kDir, f);
  Hdl hdl;
  const uint32_t seed = 12345;
  gold.load_seed(seed);
  hdl.load_seed(seed);
  std::mt19937_64 rng(excitation ? 11 : 7);
  std::uniform_int_distribution<int64_t> small(-(int64_t{4} << 19), int64_t{4} << 19);  // +-0.4 pu (x_b inside and outside the table's +-0.5 after a few updates)
  for (int i = 0; i < n_states; ++i) {
    const int64_t v = small(rng);
    gold.engine().set_state(i, v);
    hdl.write_variable(static_cast<unsigned>(i), v);
  }
  const int64_t lsb = int64_t{1} << f.dac_shift;
  const int64_t clip_hi = ((int64_t{1} << (f.dac_bits - 1)) - 1) << f.dac_shift;
  const int64_t corners[] = {fx::max_of(24), fx::min_of(24), 0, clip_hi, clip_hi + (int64_t{1} << (f.dac_shift - 1)),
                             clip_hi + (int64_t{1} << (f.dac_shift - 1)) - 1, -clip_hi - lsb,
                             -clip_hi - (int64_t{3} << (f.dac_shift - 1)), 1, -1, int64_t{1} << (f.dac_shift - 1)};
  const int64_t excitation_corners[] = {fx::max_of(24), fx::min_of(24), clip_hi, -clip_hi - lsb, lsb, -lsb,
                                        lsb - 1, -1, 2 * clip_hi, -2 * clip_hi, clip_hi / 2, -clip_hi / 2};
  std::uniform_int_distribution<int64_t> word(fx::min_of(24), fx::max_of(24));
  std::uniform_int_distribution<int64_t> moderate(-(int64_t{1} << 21), int64_t{1} << 21);
  std::uniform_int_distribution<int> pick(0, 9);
  int max_clocks = 0;
  uint32_t sum_only_clips = 0;   // channels the sum clipped whose DAC code did not
  const int updates = excitation ? 400 : 600;
  for (int k = 0; k < updates; ++k) {
    EmulatorInputs in;
    for (auto& d : in.dac) {
      const int p = pick(rng);
      d = p < 2 ? corners[static_cast<size_t>(rng() % std::size(corners))] : (p < 4 ? word(rng) : moderate(rng));
    }
    for (auto& d : in.disturbance) d = pick(rng) < 2 ? word(rng) : moderate(rng);
    if (excitation) {
      for (size_t c = 0; c < 4; ++c) {
        const int p = pick(rng);
        int64_t& e = in.excitation[c];
        e = p < 2 ? 0 : p < 5 ? excitation_corners[static_cast<size_t>(rng() % std::size(excitation_corners))]
                      : (p < 7 ? word(rng) : moderate(rng));
        bool dac_clipped = false, sum_clipped = false;
        const int64_t dac = PlantEmulatorNonlinearModel::convert(in.dac[c], f.dac_bits, f.dac_shift, &dac_clipped);
        PlantEmulatorNonlinearModel::reference(dac, e, f.dac_bits, f.dac_shift, &sum_clipped);
        sum_only_clips += sum_clipped && !dac_clipped;
      }
    }
    in.noise = (k / 50) % 2 == 0;
    gold.update(in);
    max_clocks = std::max(max_clocks, hdl.update(in));
    for (int a = 0; a < 4; ++a) ASSERT_EQ(hdl.adc(a), gold.adc()[static_cast<size_t>(a)]) << "update " << k << " adc " << a;
    for (int o = 0; o < 12; ++o) ASSERT_EQ(hdl.output(o), gold.outputs()[static_cast<size_t>(o)]) << "update " << k << " output " << o;
    if (k % 100 == 99) {
      for (int i = 0; i < n_states; ++i)
        ASSERT_EQ(hdl.read_variable(static_cast<unsigned>(i)), gold.engine().state(i)) << "update " << k << " state " << i;
    }
  }
  EXPECT_EQ(hdl.top().dac_clip_count_o, gold.dac_clips());
  EXPECT_EQ(hdl.top().adc_clip_count_o, gold.adc_clips());
  EXPECT_EQ(hdl.top().table_clamp_count_o, gold.table_clamps());
  EXPECT_GT(gold.dac_clips(), 0u) << "the corners must reach the DAC's clip";
  if (excitation) EXPECT_GT(sum_only_clips, 0u) << "the excitation corners must saturate sums the DAC did not clip";
  EXPECT_GT(gold.table_clamps(), 0u) << "the vectors must leave the force table somewhere";
  EXPECT_FALSE(hdl.top().conflict_o);
  EXPECT_LE(max_clocks, period) << "an update must fit its period";
  std::printf("plant_emulator_nonlinear%s: %d updates bit-exact; one update %d clocks (period %d; paper's ZOH update 1007); "
              "DAC clips %u (of them by the excitation's sum alone %u), ADC clips %u, table clamps %u\n",
              excitation ? " with excitation" : "", updates, max_clocks, period, gold.dac_clips(), sum_only_clips,
              gold.adc_clips(), gold.table_clamps());
}

TEST(PlantEmulatorNonlinear, BitExactOnRandomAndCornerVectors) { bit_exact_on_random_and_corner_vectors(false); }

// The excitation input (a commissioning sweep's summing point) on the same kind of vectors.
TEST(PlantEmulatorNonlinear, ExcitationBitExactOnRandomAndCornerVectors) { bit_exact_on_random_and_corner_vectors(true); }

// The sum in its own steps: the excitation reaches i_c with the DAC word it rode on, DELAY
// updates later (the modulation delay, as the C++ plant's), saturated at the DAC's range.
TEST(PlantEmulatorNonlinear, ExcitationRidesOnTheDacWordThroughTheDelay) {
  const nlohmann::json j = emulator_json();
  const EmulatorFormats f = formats(j);
  const int64_t lsb = int64_t{1} << f.dac_shift;
  const int64_t hi = ((int64_t{1} << (f.dac_bits - 1)) - 1) * lsb, lo = -(int64_t{1} << (f.dac_bits - 1)) * lsb;
  bool clipped = false;
  EXPECT_EQ(PlantEmulatorNonlinearModel::reference(100 * lsb, -30 * lsb, f.dac_bits, f.dac_shift, &clipped), 70 * lsb);
  EXPECT_FALSE(clipped);
  EXPECT_EQ(PlantEmulatorNonlinearModel::reference(100 * lsb, lsb - 1, f.dac_bits, f.dac_shift, &clipped), 100 * lsb)
      << "the excitation's bits below the DAC's LSB are not read";
  EXPECT_EQ(PlantEmulatorNonlinearModel::reference(hi, lsb, f.dac_bits, f.dac_shift, &clipped), hi);
  EXPECT_TRUE(clipped) << "saturated, not wrapped";
  EXPECT_EQ(PlantEmulatorNonlinearModel::reference(lo, fx::min_of(24), f.dac_bits, f.dac_shift, &clipped), lo);
  EXPECT_TRUE(clipped);
  EXPECT_EQ(PlantEmulatorNonlinearModel::reference(hi, fx::min_of(24), f.dac_bits, f.dac_shift, &clipped), lo);
  EXPECT_TRUE(clipped);
  // in the HDL: one update with an excitation on channel 0, then zeros; the engine's i_c input
  // (variable InputBase + 0) carries it DELAY updates later, and only then
  Hdl hdl;
  const unsigned i_c0 = 2u << (amb::contract::kAddressBits - 2);   // InputBase (hdl/plant_emulator_nonlinear.sv)
  for (int k = 0; k <= f.delay + 1; ++k) {
    EmulatorInputs in;
    in.dac[0] = 1000 * lsb;
    if (k == 0) in.excitation[0] = 234 * lsb;
    hdl.update(in);
    const int64_t want = (k == f.delay) ? 1234 * lsb : (k > f.delay ? 1000 * lsb : 0);
    EXPECT_EQ(hdl.read_variable(i_c0), want) << "update " << k;
  }
}

}  // namespace
