// Idle skipping gives the same bits: for EVERY scenario (both halves of a paired one),
// the HDL-in-the-loop run with skip_idle and without gives the same DAC words at the same clocks,
// the same ADC words at every sample, the same HDL counters, and the same hil_bench report (all
// keys but the wall-clock ones and hdl_evaluations). Short runs: 12 ms, the step at 5 ms (runup:
// 0 -> 6000 rpm in the 12 ms, so its gain schedule streams and swaps 6 designs).
// Also: the 4-lane build writes the same DAC words, earlier in each sample, and with the plant's
// 500-clock step the plant sees them at the same step boundary: the same report except the
// latency figures (which the test prints).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "bench/report.h"
#include "bench/run.h"
#include "bench/scenario.h"
#include "model/bundle.h"
#include "plant/model.h"
#include "speed_common.h"

using namespace amb::bench;
using namespace amb::bench::speed;

namespace {

constexpr double kDurationS = 0.012;

std::string model_dir() {
  const char* env = std::getenv("AMB_MODEL_DIR");
  return env ? env : AMB_MODEL_DIR;
}

const amb::model::ModelBundle& bundle() {
  static const std::shared_ptr<const amb::model::ModelBundle> b = amb::model::ModelBundle::load(model_dir());
  return *b;
}

SpeedRun run(const std::string& scenario, bool compensation_run, bool skip, int lanes = 1,
             const std::string& plant_method = "") {
  SpeedOptions o;
  o.plant_method = plant_method;
  o.model_dir = model_dir();
  o.scenario = scenario;
  o.duration_s = kDurationS;
  o.skip_idle = skip;
  o.lanes = lanes;
  o.compensation_run = compensation_run;
  o.record = true;
  o.timing = false;
  return run_scenario(bundle(), o);
}

void expect_same_counters(const LoopCounters& a, const LoopCounters& b) {
  EXPECT_EQ(a.samples, b.samples);
  EXPECT_EQ(a.overruns, b.overruns);
  EXPECT_EQ(a.mac_saturations, b.mac_saturations);
  EXPECT_EQ(a.interp_saturations, b.interp_saturations);
  EXPECT_EQ(a.interp_clamps, b.interp_clamps);
  EXPECT_EQ(a.dac_missing, b.dac_missing);
  EXPECT_EQ(a.compute_clocks_max, b.compute_clocks_max);
  EXPECT_EQ(a.adc_to_dac_clocks_max, b.adc_to_dac_clocks_max);
  EXPECT_EQ(a.adc_to_dac_clocks_min, b.adc_to_dac_clocks_min);
}

nlohmann::ordered_json report(const std::string& scenario, bool skip, int lanes = 1, const std::string& plant_method = "",
                              double duration_s = kDurationS) {
  BenchRequest rq;
  rq.plant_method = plant_method;
  rq.model_dir = model_dir();
  rq.scenario = scenario;
  if (find_scenario(scenario)->sweep) {  // its length follows from its periods: a short one, two axes
    rq.sweep_axes = "bearing_b_y,bearing_a_x";
    rq.sweep_periods = 2;
    rq.sweep_period_samples = 256;
  } else {
    rq.duration_s = duration_s;
  }
  rq.skip_idle = skip;
  rq.lanes = lanes;
  nlohmann::ordered_json j;
  EXPECT_EQ(run_bench(rq, j), 0);
  return j;
}

// Removes the keys that may differ between two equivalent runs, everywhere in the report.
void strip(nlohmann::ordered_json& j, const std::vector<std::string>& keys) {
  if (!j.is_object()) return;
  for (const std::string& k : keys) j.erase(k);
  for (auto& [k, v] : j.items()) strip(v, keys);
}

std::vector<std::string> wall_and_evaluations() {
  std::vector<std::string> keys = wall_clock_keys();
  keys.push_back("hdl_evaluations");
  // The process's peak resident memory (hardening's report keys): grows with whatever ran before
  // in this process, not a result of the run.
  keys.push_back("peak_rss_kb_start");
  keys.push_back("peak_rss_kb_end");
  return keys;
}

// The keys a 1-lane and a 4-lane run of the same scenario may differ in: those above, the latency
// counters and the lane count.
std::vector<std::string> lanes_keys() {
  std::vector<std::string> keys = wall_and_evaluations();
  for (const char* k : {"adc_to_dac_cycles", "adc_to_dac_cycles_min", "compute_cycles", "dac_hold_cycles_max", "lanes"})
    keys.push_back(k);
  return keys;
}

class EveryScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(EveryScenario, SkipIdleGivesTheSameDacWordsAtTheSameClocks) {
  const Scenario* sc = find_scenario(GetParam());
  ASSERT_NE(sc, nullptr);
  const bool paired = !sc->uncompensated_variant.empty();
  for (bool half : paired ? std::vector<bool>{true, false} : std::vector<bool>{true}) {
    const SpeedRun slow = run(GetParam(), half, false);
    const SpeedRun fast = run(GetParam(), half, true);
    SCOPED_TRACE(GetParam() + " " + slow.variant);
    ASSERT_GT(slow.dac_writes.size(), 4 * 200u);  // 240 samples, 4 channels each
    ASSERT_EQ(slow.dac_writes.size(), fast.dac_writes.size());
    size_t differing = 0;
    for (size_t i = 0; i < slow.dac_writes.size(); ++i) {
      const DacWrite& a = slow.dac_writes[i];
      const DacWrite& b = fast.dac_writes[i];
      if (a.clock != b.clock || a.tick_clock != b.tick_clock || a.channel != b.channel || a.word != b.word) ++differing;
    }
    EXPECT_EQ(differing, 0u);
    EXPECT_EQ(slow.adc_words, fast.adc_words);
    expect_same_counters(slow.counters, fast.counters);
    EXPECT_EQ(slow.peak_error_pu, fast.peak_error_pu);  // bit for bit, not approximately
    EXPECT_EQ(slow.design_swaps, fast.design_swaps);
    EXPECT_EQ(slow.bank_swap_count, fast.bank_swap_count);
    if (sc->speed_ramp) {  // the run-up changes design 6 times in 12 ms (0 -> 6000 rpm), each checked against the HDL
      EXPECT_EQ(slow.design_swaps.size(), 6u);
      EXPECT_EQ(slow.bank_swap_count, 7u);  // and the start-up load's swap
      std::printf("%-12s %zu design swaps at the same ticks with and without skipping\n", GetParam().c_str(),
                  slow.design_swaps.size());
    }
    EXPECT_LT(fast.counters.evaluations, slow.counters.evaluations / 2);
    std::printf("%-12s %-22s %zu DAC writes identical; evaluated %llu of %llu clock edges (%.1f %%)\n",
                GetParam().c_str(), slow.variant.c_str(), slow.dac_writes.size(),
                static_cast<unsigned long long>(fast.counters.evaluations),
                static_cast<unsigned long long>(slow.counters.evaluations),
                100.0 * static_cast<double>(fast.counters.evaluations) / static_cast<double>(slow.counters.evaluations));
  }
}

TEST_P(EveryScenario, SkipIdleGivesTheSameReport) {
  nlohmann::ordered_json slow = report(GetParam(), false), fast = report(GetParam(), true);
  ASSERT_GT(slow.at("hdl_evaluations").get<uint64_t>(), fast.at("hdl_evaluations").get<uint64_t>());
  strip(slow, wall_and_evaluations());
  strip(fast, wall_and_evaluations());
  EXPECT_EQ(slow.dump(), fast.dump());
}

INSTANTIATE_TEST_SUITE_P(Scenarios, EveryScenario,
                         ::testing::Values("step", "disturbance", "rigid", "compensation", "unbalance", "runup", "sweep"));

TEST(EveryScenarioListed, TheTestCoversEveryScenario) {
  // A new scenario must be added to the list above.
  std::vector<std::string> names;
  for (const Scenario& s : scenarios()) names.push_back(s.name);
  EXPECT_EQ(names, (std::vector<std::string>{"step", "disturbance", "rigid", "compensation", "unbalance", "runup",
                                              "sweep"}));
}

// The 4-lane build: the same DAC words (the accumulators are exact, only write-back rounds), each
// written no later (most earlier) in its sample; at the 500-clock plant step the plant takes both from the same
// step boundary, so the whole closed loop is the same apart from the latency counters.
TEST(Lanes, FourLanesWriteTheSameWordsEarlier) {
  const SpeedRun one = run("disturbance", true, true, 1);
  const SpeedRun four = run("disturbance", true, true, 4);
  ASSERT_EQ(one.dac_writes.size(), four.dac_writes.size());
  size_t words_differ = 0, later = 0, earlier = 0, other_step = 0;
  for (size_t i = 0; i < one.dac_writes.size(); ++i) {
    const DacWrite& a = one.dac_writes[i];
    const DacWrite& b = four.dac_writes[i];
    if (a.channel != b.channel || a.word != b.word || a.tick_clock != b.tick_clock) ++words_differ;
    if (b.clock > a.clock) ++later;
    if (b.clock < a.clock) ++earlier;
    if ((a.clock + 499) / 500 != (b.clock + 499) / 500) ++other_step;
  }
  EXPECT_EQ(words_differ, 0u);
  EXPECT_EQ(later, 0u);
  EXPECT_GT(earlier, one.dac_writes.size() / 2);
  std::printf("lanes 1 vs 4: %zu of %zu DAC writes earlier, none later\n", earlier, one.dac_writes.size());
  EXPECT_EQ(other_step, 0u);
  EXPECT_EQ(one.adc_words, four.adc_words);
  nlohmann::ordered_json r1 = report("disturbance", true, 1), r4 = report("disturbance", true, 4);
  std::printf("lanes 1 vs 4: ADC-to-DAC %d vs %d clocks, compute %d vs %d clocks; same DAC words\n",
              r1.at("adc_to_dac_cycles").get<int>(), r4.at("adc_to_dac_cycles").get<int>(),
              r1.at("compute_cycles").get<int>(), r4.at("compute_cycles").get<int>());
  EXPECT_LT(r4.at("adc_to_dac_cycles").get<int>(), r1.at("adc_to_dac_cycles").get<int>());
  strip(r1, lanes_keys());
  strip(r4, lanes_keys());
  EXPECT_EQ(r1.dump(), r4.dump());
}

// The four lanes share the program bank's words (a quarter each, config/hardware.toml), so a gain-scheduled
// swap streams as many words at 4 lanes as at 1 and takes effect at the same clock: the run-up's closed loop,
// its swaps included, is the same apart from the latency counters.
TEST(Lanes, FourLanesSwapDesignsAtTheSameClocks) {
  nlohmann::ordered_json r1 = report("runup", true, 1, "", 0.1), r4 = report("runup", true, 4, "", 0.1);
  const auto& s1 = r1.at("gain_schedule");
  const auto& s4 = r4.at("gain_schedule");
  ASSERT_GE(s1.at("swaps_effective").get<int>(), 1) << "the run must reach the first swap (550 rpm, 0.0917 s)";
  EXPECT_EQ(s1.at("words_per_swap"), s4.at("words_per_swap"));
  EXPECT_EQ(s1.at("swaps").dump(), s4.at("swaps").dump());
  std::printf("lanes 1 vs 4, runup 0.1 s: %d swap(s) of %d words, effective at clock %llu in both\n",
              s1.at("swaps_effective").get<int>(), s1.at("words_per_swap").get<int>(),
              static_cast<unsigned long long>(s1.at("swaps").at(0).at("effect_clock").get<uint64_t>()));
  strip(r1, lanes_keys());
  strip(r4, lanes_keys());
  EXPECT_EQ(r1.dump(), r4.dump());
}

// The plant's transition step (host/plant/plant.h): skipping idle clocks gives the same bits with it
// too (the plant is stepped at the same boundaries with the same inputs either way).
TEST(TransitionStep, SkipIdleGivesTheSameDacWords) {
  const SpeedRun slow = run("disturbance", true, false, 1, "transition");
  const SpeedRun fast = run("disturbance", true, true, 1, "transition");
  ASSERT_GT(slow.dac_writes.size(), 4 * 200u);
  ASSERT_EQ(slow.dac_writes.size(), fast.dac_writes.size());
  size_t differing = 0;
  for (size_t i = 0; i < slow.dac_writes.size(); ++i) {
    const DacWrite& a = slow.dac_writes[i];
    const DacWrite& b = fast.dac_writes[i];
    if (a.clock != b.clock || a.channel != b.channel || a.word != b.word) ++differing;
  }
  EXPECT_EQ(differing, 0u);
  EXPECT_EQ(slow.adc_words, fast.adc_words);
  EXPECT_EQ(slow.peak_error_pu, fast.peak_error_pu);
  nlohmann::ordered_json a = report("disturbance", false, 1, "transition"), b = report("disturbance", true, 1, "transition");
  EXPECT_EQ(a.at("plant_step_method"), "transition");
  strip(a, wall_and_evaluations());
  strip(b, wall_and_evaluations());
  EXPECT_EQ(a.dump(), b.dump());
}

// The `disturbance` scenario's report (its default 0.15 s) with the plant's RK4 and transition
// steps, side by side. The two plants differ by ~1e-7 of the response (tests/host_plant accuracy:
// the held force-field residual), i.e. ~1e-5 um against an ADC LSB of 0.24 um, so the ADC words
// can differ only where a value lies that close to a rounding threshold, and each such flip is one
// LSB into a stable loop. Bounds: the peak within one ADC LSB, the times (peak, settling,
// recovery) within one sample, and the same verdicts.
TEST(TransitionStep, DisturbanceReportFiguresAgreeWithRk4) {
  const Scenario* sc = find_scenario("disturbance");
  ASSERT_NE(sc, nullptr);
  const nlohmann::ordered_json rk4 = report("disturbance", true, 1, "rk4", sc->duration_s);
  const nlohmann::ordered_json tr = report("disturbance", true, 1, "transition", sc->duration_s);
  EXPECT_EQ(rk4.at("plant_step_method"), "rk4");
  EXPECT_EQ(tr.at("plant_step_method"), "transition");
  const double lsb = rk4.at("adc_lsb_pu").get<double>(), ts = 5e-5;
  std::printf("disturbance, %.2f s, HDL in the loop: %-28s %14s %14s %12s\n", sc->duration_s, "figure", "rk4",
              "transition", "difference");
  auto row = [&](const char* what, double a, double b) {
    std::printf("  %-28s %14.7g %14.7g %12.3g\n", what, a, b, b - a);
  };
  auto number = [](const nlohmann::ordered_json& j, const char* key) { return j.at(key).get<double>(); };
  const char* keys[] = {"sensor1_peak_pu", "sensor1_peak_um", "sensor1_peak_time_s", "settling_time_s",
                        "steady_state_error_pu", "steady_state_rms_pu", "final_window_max_error_pu", "max_current_a",
                        "max_bearing_displacement_pu"};
  for (const char* k : keys) row(k, number(rk4, k), number(tr, k));
  const double rec_a = rk4.at("fault").at("outcome_time_s").get<double>();
  const double rec_b = tr.at("fault").at("outcome_time_s").get<double>();
  row("recovery (fault.outcome_time_s)", rec_a, rec_b);
  const double peak_diff = std::fabs(number(tr, "sensor1_peak_pu") - number(rk4, "sensor1_peak_pu"));
  std::printf("  bounds: peak 1 ADC LSB = %.3g pu (margin %.3gx), times 1 sample = %g s\n", lsb,
              peak_diff > 0.0 ? lsb / peak_diff : INFINITY, ts);
  EXPECT_NEAR(number(tr, "sensor1_peak_pu"), number(rk4, "sensor1_peak_pu"), lsb);
  EXPECT_NEAR(number(tr, "sensor1_peak_time_s"), number(rk4, "sensor1_peak_time_s"), ts * 1.0001);
  EXPECT_NEAR(number(tr, "settling_time_s"), number(rk4, "settling_time_s"), ts * 1.0001);
  EXPECT_NEAR(rec_b, rec_a, ts * 1.0001);
  EXPECT_EQ(rk4.at("stable"), tr.at("stable"));
  EXPECT_EQ(rk4.at("touchdown"), tr.at("touchdown"));
  EXPECT_EQ(rk4.at("fault").at("outcome"), tr.at("fault").at("outcome"));
}

TEST(Lanes, AQuadraticFourLaneRunIsAUsageError) {
  BenchRequest rq;
  rq.model_dir = model_dir();
  rq.scenario = "disturbance";
  rq.lanes = 4;
  rq.interpolator = "quadratic";
  nlohmann::ordered_json j;
  EXPECT_THROW(run_bench(rq, j), UsageError);
}

}  // namespace
