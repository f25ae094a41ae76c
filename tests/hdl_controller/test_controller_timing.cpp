// Timing of the Verilated amb_controller: the sample budget (compute + interpolation within the
// 5000 clocks of Ts), the ADC-to-DAC latency beside Ts, overruns (a late tick is counted and its
// sample skipped, never mixed), one-clock stepping against the fast path, a program swap at run
// time through the second port (shadow bank + swap), and the host interface's errors.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <unistd.h>
#include <stdexcept>

#include "controller_bench.h"
#include "golden/controller_model.h"

namespace {

using amb::golden::ControllerModel;
using amb::test::HdlSample;
using amb::verilated::AmbControllerModel;
using amb::verilated::ControllerDacWrite;
namespace t = amb::test;

constexpr int kBudgetSamples = 3000;


// Closed-loop samples through the HDL; returns (max compute, min/max ADC-to-DAC) over them.
struct Timing {
  int max_compute = 0, min_latency = 1 << 30, max_latency = 0, max_mac = 0;
};

Timing run_timing(const std::string& variant, int samples) {
  AmbControllerModel hdl;
  hdl.load_program(t::controller_program(variant));
  hdl.set_compensation(t::read_program(variant).compensated);
  HdlSample record;
  t::attach(hdl, record);
  t::LinearPlant plant(t::model_dir() + "/plant.json");
  t::Scenario scenario = t::default_scenario(99);
  Timing out;
  hdl.set_enable(true);
  for (int k = 0; k < samples; ++k) {
    scenario.next();
    const Eigen::Vector4d x_m = plant.output() + scenario.noise();
    for (int j = 0; j < 4; ++j) {
      hdl.set_adc_word(j, t::adc_word(x_m[j]));
      hdl.set_reference_word(j, t::adc_word(scenario.reference()[j]));
    }
    record = HdlSample{};
    hdl.advance_fast(t::kSampleClocks);
    out.max_compute = std::max(out.max_compute, record.compute_clocks);
    out.max_mac = std::max(out.max_mac, record.mac_clocks);
    out.min_latency = std::min(out.min_latency, record.adc_to_dac_clocks);
    out.max_latency = std::max(out.max_latency, record.adc_to_dac_clocks);
    Eigen::Vector4d i_c;
    for (int j = 0; j < 4; ++j) i_c[j] = t::pu(hdl.dac_word(j));
    plant.step(i_c, scenario.disturbance());
  }
  EXPECT_EQ(hdl.counters().overruns, 0u);
  return out;
}

class ControllerBudget : public ::testing::TestWithParam<std::string> {};

// Compute plus interpolation within the sample period, and the latency printed beside Ts.
TEST_P(ControllerBudget, FitsTheSamplePeriod) {
  const std::string variant = GetParam();
  const t::VariantProgram program = t::read_program(variant);
  const Timing timing = run_timing(variant, kBudgetSamples);
  std::printf("budget  %-22s compute + interpolation: budget %d clocks (Ts = 50 us), ours %d (max of %d samples; "
              "MAC %d, %d non-zero coefficients), margin %d clocks; gen predicted <= %d\n",
              variant.c_str(), t::kSampleClocks, timing.max_compute, kBudgetSamples, timing.max_mac,
              program.nonzero_coefficients, t::kSampleClocks - timing.max_compute, program.predicted_compute_clocks);
  std::printf("latency %-22s ADC-to-DAC %d..%d clocks = %.2f..%.2f us beside Ts = 50 us (%.1f %% of Ts)%s\n",
              variant.c_str(), timing.min_latency, timing.max_latency, timing.min_latency * 0.01,
              timing.max_latency * 0.01, 100.0 * timing.max_latency / t::kSampleClocks,
              program.compensated ? ", including the interpolation" : "");
  EXPECT_LE(timing.max_compute, t::kSampleClocks);
  // gen/controller_programs.py refuses what does not fit; its prediction must be an upper bound
  EXPECT_LE(timing.max_compute, program.predicted_compute_clocks);
  EXPECT_GT(timing.max_latency, 0);
  EXPECT_LT(timing.max_latency, timing.max_compute);
}

// Without controller.json there is nothing to instantiate: say why instead of passing quietly.
TEST(ControllerBudgetModel, ControllerVariantsPresent) { ASSERT_EQ(t::variants_problem(), ""); }
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(ControllerBudget);

INSTANTIATE_TEST_SUITE_P(Variants, ControllerBudget, ::testing::ValuesIn(t::variants()),
                         [](const ::testing::TestParamInfo<std::string>& info) { return info.param; });

// A tick while a sample still runs (here: the timer restarted by enable) is an overrun: it is
// counted, nothing is latched for it, and the running sample completes exactly as it would have.
TEST(ControllerOverrun, LateTickIsCountedAndSkipped) {
  ASSERT_FALSE(t::variants().empty()) << t::variants_problem();
  const std::string variant = t::variants().front();
  AmbControllerModel hdl;
  hdl.load_program(t::controller_program(variant));
  hdl.set_compensation(t::read_program(variant).compensated);
  ControllerModel golden = t::golden_controller(variant);
  HdlSample record;
  t::attach(hdl, record);
  const std::array<int64_t, 4> adc1{100000, -200000, 300000, -50000}, ref{0, 0, 0, 0};
  const std::array<int64_t, 4> adc2{-700000, 10, 20, 30};
  for (int j = 0; j < 4; ++j) {
    hdl.set_adc_word(j, adc1[j]);
    hdl.set_reference_word(j, ref[j]);
  }
  hdl.set_enable(true);
  hdl.advance(100);                       // sample 1 is running
  EXPECT_FALSE(hdl.quiescent());
  for (int j = 0; j < 4; ++j) hdl.set_adc_word(j, adc2[j]);   // what the late tick would latch
  hdl.set_enable(false);
  hdl.advance(1);                         // timer back to 0
  hdl.set_enable(true);
  hdl.advance(1);                         // tick while sample 1 runs: overrun
  const uint64_t late_tick = hdl.clocks();
  hdl.finish_sample();
  const auto golden1 = golden.step(adc1, ref);
  ASSERT_EQ(record.dac_writes.size(), golden1.dac_writes.size());
  for (std::size_t n = 0; n < golden1.dac_writes.size(); ++n) {
    EXPECT_EQ(record.dac_writes[n].offset, golden1.dac_writes[n].offset);
    EXPECT_EQ(record.dac_writes[n].word, golden1.dac_writes[n].word) << "the late sample was mixed in";
  }
  EXPECT_EQ(record.compute_clocks, golden1.compute_clocks);
  auto c = hdl.counters();
  EXPECT_EQ(c.overruns, 1u);
  EXPECT_EQ(c.samples, 1u);
  std::printf("overrun: tick at clock %llu during a %d-clock sample: overruns %u, samples %u\n",
              static_cast<unsigned long long>(late_tick), golden1.compute_clocks, c.overruns, c.samples);
  // the next regular tick (5000 clocks after the late one) takes adc2 as a normal sample
  record = HdlSample{};
  hdl.advance_fast(late_tick + t::kSampleClocks - hdl.clocks());
  hdl.finish_sample();
  const auto golden2 = golden.step(adc2, ref);
  ASSERT_EQ(record.dac_writes.size(), golden2.dac_writes.size());
  for (std::size_t n = 0; n < golden2.dac_writes.size(); ++n) EXPECT_EQ(record.dac_writes[n].word, golden2.dac_writes[n].word);
  c = hdl.counters();
  EXPECT_EQ(c.samples, 2u);
  EXPECT_EQ(c.overruns, 1u);
}

// One clock at a time (the lock-step bench), n clocks evaluated one by one, and the idle-skipping fast
// path give the same DAC writes at the same clocks.
TEST(ControllerClocking, StepAdvanceAndFastPathAgree) {
  ASSERT_FALSE(t::variants().empty()) << t::variants_problem();
  const std::string variant = t::variants().back();
  const bool compensated = t::read_program(variant).compensated;
  constexpr int kSamples = 60;
  std::vector<std::vector<ControllerDacWrite>> logs(3);
  std::vector<uint64_t> evaluations(3);
  for (int mode = 0; mode < 3; ++mode) {
    AmbControllerModel hdl;
    hdl.load_program(t::controller_program(variant));
    hdl.set_compensation(compensated);
    hdl.on_dac_write([&logs, mode](const ControllerDacWrite& w) { logs[mode].push_back(w); });
    const uint64_t start = hdl.clocks();
    hdl.set_enable(true);
    for (int k = 0; k < kSamples; ++k) {
      for (int j = 0; j < 4; ++j) {
        hdl.set_adc_word(j, (k * 7919 + j * 104729) % 400000 - 200000);
        hdl.set_reference_word(j, (k % 3) * 1000 * j);
      }
      if (mode == 0) {
        for (int c = 0; c < t::kSampleClocks; ++c) hdl.step();
      } else if (mode == 1) {
        hdl.advance(t::kSampleClocks);
      } else {
        hdl.advance_fast(t::kSampleClocks);
      }
    }
    EXPECT_EQ(hdl.clocks() - start, static_cast<uint64_t>(kSamples) * t::kSampleClocks);
    evaluations[mode] = hdl.evaluations();
  }
  ASSERT_FALSE(logs[0].empty());
  for (int mode = 1; mode < 3; ++mode) {
    ASSERT_EQ(logs[mode].size(), logs[0].size());
    for (std::size_t n = 0; n < logs[0].size(); ++n) {
      EXPECT_EQ(logs[mode][n].clock, logs[0][n].clock);
      EXPECT_EQ(logs[mode][n].tick_clock, logs[0][n].tick_clock);
      EXPECT_EQ(logs[mode][n].channel, logs[0][n].channel);
      EXPECT_EQ(logs[mode][n].word, logs[0][n].word);
    }
  }
  std::printf("clocking: %zu DAC writes identical; evaluated clocks step %llu, advance %llu, fast %llu\n",
              logs[0].size(), static_cast<unsigned long long>(evaluations[0]),
              static_cast<unsigned long long>(evaluations[1]), static_cast<unsigned long long>(evaluations[2]));
  EXPECT_LT(evaluations[2], evaluations[1] / 2);
}

// Swapping the controller variant at run time through the program port: no rebuild, and the
// swapped-in program runs exactly as the golden model of that variant.
TEST(ControllerProgramSwap, VariantSwapThroughSecondPort) {
  const std::vector<std::string> vs = t::variants();
  ASSERT_GE(vs.size(), 2u) << t::variants_problem();
  AmbControllerModel hdl;
  HdlSample record;
  t::attach(hdl, record);
  for (const std::string& variant : {vs[0], vs[1], vs[0]}) {
    hdl.set_enable(false);
    hdl.finish_sample();
    hdl.load_program(t::controller_program(variant));   // also clears the states
    const bool compensated = t::read_program(variant).compensated;
    hdl.set_compensation(compensated);
    ControllerModel golden = t::golden_controller(variant);
    hdl.set_enable(true);
    for (int k = 0; k < 50; ++k) {
      std::array<int64_t, 4> adc{}, ref{};
      for (int j = 0; j < 4; ++j) {
        adc[j] = ((k + 1) * (j + 3) * 12345) % 300000 - 150000;
        ref[j] = 0;
        hdl.set_adc_word(j, adc[j]);
        hdl.set_reference_word(j, ref[j]);
      }
      record = HdlSample{};
      hdl.advance_fast(t::kSampleClocks);
      const auto g = golden.step(adc, ref);
      ASSERT_EQ(record.dac_writes.size(), g.dac_writes.size()) << variant << " sample " << k;
      for (std::size_t n = 0; n < g.dac_writes.size(); ++n) {
        ASSERT_EQ(record.dac_writes[n].word, g.dac_writes[n].word) << variant << " sample " << k;
        ASSERT_EQ(record.dac_writes[n].offset, g.dac_writes[n].offset) << variant << " sample " << k;
      }
    }
  }
  std::printf("program swap: %s -> %s -> %s through the second port, bit-exact after each swap\n", vs[0].c_str(),
              vs[1].c_str(), vs[0].c_str());
}

// The program port reaches the shadow bank: it reads back what load_program_shadow wrote, word
// for word; after the swap the shadow is the bank that was active before (here: still empty).
TEST(ControllerProgramSwap, ProgramPortReadsBackTheShadow) {
  ASSERT_FALSE(t::variants().empty()) << t::variants_problem();
  const std::string variant = t::variants().front();
  AmbControllerModel hdl;
  EXPECT_EQ(hdl.active_bank(), 0);
  hdl.load_program_shadow(t::controller_program(variant));
  EXPECT_EQ(hdl.active_bank(), 0);
  EXPECT_EQ(hdl.bank_swap_count(), 0u);
  const int depth = hdl.prog_depth();
  const auto words = amb::golden::read_memh(t::image_dir(variant) + "/prog_lane0.memh", 46, depth);
  const int addresses[] = {0, 1, 2, 17, 100, 1000, depth - 1};
  for (int a : addresses) EXPECT_EQ(hdl.read_shadow_word(0, a), words[a]) << "address " << a;
  hdl.request_swap();
  EXPECT_TRUE(hdl.swap_pending());
  hdl.step();   // idle: the swap happens at this edge
  EXPECT_FALSE(hdl.swap_pending());
  EXPECT_EQ(hdl.active_bank(), 1);
  EXPECT_EQ(hdl.bank_swap_count(), 1u);
  for (int a : addresses) EXPECT_EQ(hdl.read_shadow_word(0, a), 0u) << "address " << a;
  // reset keeps the active bank (the wrapper re-selects it), so the loaded program still runs
  hdl.reset();
  EXPECT_EQ(hdl.active_bank(), 1);
  for (int a : addresses) EXPECT_EQ(hdl.read_shadow_word(0, a), 0u) << "address " << a;
  EXPECT_THROW(hdl.write_shadow_word(0, depth, 0), std::out_of_range);
  EXPECT_THROW(hdl.write_shadow_word(1, 0, 0), std::out_of_range);
  EXPECT_THROW(hdl.write_shadow_word(0, 0, uint64_t{1} << 46), std::out_of_range);
}

TEST(ControllerHost, ClearErrors) {
  AmbControllerModel hdl;
  try {  // the image is read by host/model, which names the file and the fix
    hdl.load_program(amb::model::read_controller_program("/nonexistent/controller/dir", 1));
    FAIL() << "no error for a missing program";
  } catch (const amb::model::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/controller/dir/program.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("python -m gen build"), std::string::npos) << e.what();
  }
  // an image for another build is refused before a word is written
  ASSERT_FALSE(t::variants().empty()) << t::variants_problem();
  amb::model::ControllerProgram four = t::controller_program(t::variants().front());
  four.lane_words.resize(4, four.lane_words.front());
  EXPECT_THROW(hdl.load_program(four), std::invalid_argument);
  amb::model::ControllerProgram short_image = t::controller_program(t::variants().front());
  short_image.lane_words.front().pop_back();
  EXPECT_THROW(hdl.load_program(short_image), std::invalid_argument);
  EXPECT_THROW(hdl.set_adc(0, 2.5), std::out_of_range);
  EXPECT_THROW(hdl.set_adc_word(4, 0), std::out_of_range);
  ASSERT_FALSE(t::variants().empty()) << t::variants_problem();
  hdl.load_program(t::controller_program(t::variants().front()));
  hdl.set_enable(true);
  hdl.advance(3);                           // a sample is in progress
  EXPECT_FALSE(hdl.quiescent());
  EXPECT_THROW(hdl.state_word(0), std::logic_error);
  hdl.finish_sample();
  EXPECT_TRUE(hdl.quiescent());
  EXPECT_NO_THROW(hdl.state_word(0));
}

// Tracing on request: an FST file of the clocks run, closed by the destructor (final() called).
TEST(ControllerHost, FstTraceOnRequest) {
  ASSERT_FALSE(t::variants().empty()) << t::variants_problem();
  const std::filesystem::path path = std::filesystem::temp_directory_path() / ("amb_controller_trace_" + std::to_string(::getpid()) + ".fst");
  std::filesystem::remove(path);
  {
    AmbControllerModel::Options o;
    o.fst_path = path.string();
    AmbControllerModel hdl(o);
    hdl.load_program(t::controller_program(t::variants().front()));
    hdl.set_enable(true);
    hdl.advance(2 * t::kSampleClocks);
    EXPECT_EQ(hdl.counters().samples, 2u);
  }
  ASSERT_TRUE(std::filesystem::exists(path)) << path;
  const auto bytes = std::filesystem::file_size(path);
  std::printf("trace: %s, %llu bytes for %d clocks\n", path.string().c_str(), static_cast<unsigned long long>(bytes),
              2 * t::kSampleClocks + amb::contract::controller_lane_depth(AmbControllerModel::kLanes));
  EXPECT_GT(bytes, 1000u);
  std::filesystem::remove(path);
}

}  // namespace
