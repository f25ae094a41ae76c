// Bit-exactness of the Verilated amb_controller against the golden model
// (host/golden/controller_model.h = golden MAC engine + golden interpolator + the controller's
// sequencing), for every controller variant of build/model/controller.json: every DAC word and
// the clock (offset from the tick) at which it is written, the compute / ADC-to-DAC / MAC clocks
// of every sample, and the saturation, clamp and missing-DAC counters.
//
// Inputs per variant: 10,000 samples in a closed loop with the linear per-unit plant (seeded
// reference steps, disturbance steps and measurement noise: realistic amplitudes), then 1,000
// samples of full-scale random words with the compensation switched at random (saturating
// rows, interpolator clamps and limits, programs that do not match the switch).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <random>
#include <sstream>

#include "controller_bench.h"
#include "golden/controller_model.h"

namespace {

using amb::golden::ControllerModel;
using amb::golden::ControllerSampleResult;
using amb::test::HdlSample;
using amb::verilated::AmbControllerModel;
using amb::verilated::Interpolator;
namespace t = amb::test;

constexpr int kClosedLoopSamples = 10000;
constexpr int kRandomSamples = 1000;
// scripts/sanitize.sh sets AMB_TEST_FRACTION=0.2: the instrumented build runs ~5x slower; a
// fifth of the samples (2000 closed-loop + 200 random) still drive every path (the counts are printed).
int scaled(int samples) {
  const char* f = std::getenv("AMB_TEST_FRACTION");
  const double fraction = f ? std::clamp(std::atof(f), 0.01, 1.0) : 1.0;
  return std::max(1, static_cast<int>(std::lround(samples * fraction)));
}

// Compares one sample; returns false (with a message) at the first difference.
bool same_sample(const ControllerSampleResult& g, const HdlSample& h, int k, std::string* why) {
  std::ostringstream out;
  if (g.dac_writes.size() != h.dac_writes.size()) {
    out << "sample " << k << ": golden writes " << g.dac_writes.size() << " DAC words, HDL " << h.dac_writes.size();
  } else {
    for (std::size_t n = 0; n < g.dac_writes.size(); ++n) {
      const auto& a = g.dac_writes[n];
      const auto& b = h.dac_writes[n];
      if (a.offset != b.offset || a.channel != b.channel || a.word != b.word) {
        out << "sample " << k << ", DAC write " << n << ": golden (clock " << a.offset << ", ch " << a.channel
            << ", word " << a.word << "), HDL (clock " << b.offset << ", ch " << b.channel << ", word " << b.word
            << ")";
        break;
      }
    }
  }
  if (out.str().empty() && (g.compute_clocks != h.compute_clocks || g.adc_to_dac_clocks != h.adc_to_dac_clocks ||
                            g.mac_clocks != h.mac_clocks))
    out << "sample " << k << ": clocks golden (compute " << g.compute_clocks << ", adc-dac " << g.adc_to_dac_clocks
        << ", mac " << g.mac_clocks << "), HDL (" << h.compute_clocks << ", " << h.adc_to_dac_clocks << ", "
        << h.mac_clocks << ")";
  *why = out.str();
  return why->empty();
}

struct Totals {
  uint32_t mac_saturations = 0, interp_saturations = 0, interp_clamps = 0, dac_missing = 0;
  int dac_words = 0;
};

void run_variant(const std::string& variant, Interpolator method, int closed_loop_samples, int random_samples,
                 uint64_t seed) {
  const auto t0 = std::chrono::steady_clock::now();
  AmbControllerModel::Options options;
  options.interpolator = method;
  AmbControllerModel hdl(options);
  hdl.load_program(t::controller_program(variant));
  ControllerModel golden(t::controller_layout(), t::golden_method(method),
                         amb::golden::make_interpolation(t::golden_method(method), t::model_dir() + "/interp"));
  golden.load_program_dir(t::image_dir(variant));
  golden.clear_states();
  const bool compensated = t::read_program(variant).compensated;
  hdl.set_compensation(compensated);
  golden.set_compensation(compensated);

  HdlSample record;
  t::attach(hdl, record);
  t::LinearPlant plant(t::model_dir() + "/plant.json");
  t::Scenario scenario = t::default_scenario(seed);
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ull);
  std::uniform_int_distribution<int64_t> word(-(int64_t{1} << 23), (int64_t{1} << 23) - 1);
  Totals golden_totals;
  hdl.set_enable(true);
  const int total = closed_loop_samples + random_samples;
  for (int k = 0; k < total; ++k) {
    std::array<int64_t, 4> adc{}, ref{};
    if (k < closed_loop_samples) {
      scenario.next();
      const Eigen::Vector4d x_m = plant.output() + scenario.noise();
      for (int j = 0; j < 4; ++j) {
        adc[j] = t::adc_word(x_m[j]);
        ref[j] = t::adc_word(scenario.reference()[j]);
      }
    } else {
      for (int j = 0; j < 4; ++j) {
        adc[j] = word(rng);
        ref[j] = word(rng);
      }
      const bool on = (rng() & 1u) != 0;
      hdl.set_compensation(on);
      golden.set_compensation(on);
    }
    for (int j = 0; j < 4; ++j) {
      hdl.set_adc_word(j, adc[j]);
      hdl.set_reference_word(j, ref[j]);
    }
    record = HdlSample{};
    hdl.advance_fast(t::kSampleClocks);
    const ControllerSampleResult g = golden.step(adc, ref);
    std::string why;
    ASSERT_TRUE(same_sample(g, record, k, &why)) << variant << ": " << why;
    golden_totals.mac_saturations += g.mac_saturations;
    golden_totals.interp_saturations += g.interp_saturations;
    golden_totals.interp_clamps += g.interp_clamps;
    golden_totals.dac_missing += g.dac_missing;
    golden_totals.dac_words += static_cast<int>(g.dac_writes.size());
    if (k < closed_loop_samples) {
      Eigen::Vector4d i_c;
      for (int j = 0; j < 4; ++j) i_c[j] = t::pu(hdl.dac_word(j));
      plant.step(i_c, scenario.disturbance());
    }
  }
  const auto c = hdl.counters();
  EXPECT_EQ(c.samples, static_cast<uint32_t>(total));
  EXPECT_EQ(c.overruns, 0u);
  EXPECT_FALSE(c.conflict);
  EXPECT_EQ(c.mac_saturations, golden_totals.mac_saturations);
  EXPECT_EQ(c.interp_saturations, golden_totals.interp_saturations);
  EXPECT_EQ(c.interp_clamps, golden_totals.interp_clamps);
  EXPECT_EQ(c.dac_missing, golden_totals.dac_missing);
  // the full-scale segment must really reach the saturating paths, else it proves little
  EXPECT_GT(golden_totals.mac_saturations, 0u) << variant << ": the random segment saturated no row";
  if (compensated) EXPECT_GT(golden_totals.interp_clamps, 0u) << variant << ": no interpolator clamp exercised";
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("bit-exact %-22s %-13s %6d samples, %7d DAC words, saturations mac/interp %u/%u, clamps %u, "
              "missing %u, %llu clocks (%llu evaluated) in %.2f s\n",
              variant.c_str(), method == Interpolator::kQuadratic ? "quadratic" : "sum-of-areas", total,
              golden_totals.dac_words, c.mac_saturations, c.interp_saturations, c.interp_clamps, c.dac_missing,
              static_cast<unsigned long long>(hdl.clocks()), static_cast<unsigned long long>(hdl.evaluations()),
              seconds);
}

class ControllerBitExact : public ::testing::TestWithParam<std::string> {};

TEST_P(ControllerBitExact, SumOfAreas) {
  run_variant(GetParam(), Interpolator::kSumOfAreas, scaled(kClosedLoopSamples), scaled(kRandomSamples), 20240601);
}

// Without controller.json there is nothing to instantiate: say why instead of passing quietly.
TEST(ControllerBitExactModel, ControllerVariantsPresent) { ASSERT_EQ(t::variants_problem(), ""); }
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(ControllerBitExact);

INSTANTIATE_TEST_SUITE_P(Variants, ControllerBitExact, ::testing::ValuesIn(t::variants()),
                         [](const ::testing::TestParamInfo<std::string>& info) { return info.param; });

// The other interpolator build (2nd-order surfaces) with the compensated variants.
TEST(ControllerBitExactQuadratic, CompensatedVariants) {
  int tested = 0;
  for (const std::string& v : t::variants()) {
    if (!t::read_program(v).compensated) continue;
    run_variant(v, Interpolator::kQuadratic, scaled(kClosedLoopSamples), scaled(kRandomSamples), 777);
    ++tested;
  }
  EXPECT_GT(tested, 0) << "controller.json has no compensated variant";
}

}  // namespace
