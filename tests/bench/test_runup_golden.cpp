// The run-up's gain schedule against the golden controller, sample by sample (ctest
// bench.runup.golden, label scenario): `runup` (0 -> 6000 rpm over 1 s, flexible_balanced,
// the schedule on), HDL in the loop with --skip-idle, every ADC word and DAC write recorded. The
// golden ControllerModel (host/golden, bit-exact with the HDL) is then fed the same ADC words and
// switched to each design at the tick the schedule planned (its shadow bank loaded with the image
// and swapped at that sample boundary, the states kept): every DAC word of every sample must be the
// HDL's, bit for bit. So each sample ran entirely on the planned design with the states carried
// over. The same golden run with each switch one sample late must differ (the check can fail).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>

#include "amb_controller_model.h"
#include "bench/gain_schedule.h"
#include "bench/hdl_loop.h"
#include "bench/scenario.h"
#include "golden/controller_model.h"
#include "model/bundle.h"
#include "plant/model.h"
#include "speed_common.h"

using namespace amb::bench;

namespace {

std::string model_dir() {
  const char* env = std::getenv("AMB_MODEL_DIR");
  return env ? env : AMB_MODEL_DIR;
}

// Replays the recorded ADC words through the golden controller, switching to design i + 1 at
// `effects[i] + shift` samples' ticks; returns the samples whose DAC words differ from the HDL's.
struct Replay {
  uint64_t samples = 0, differing = 0, first_differing = 0;
};

Replay replay(const speed::SpeedRun& run, const std::vector<DesignChoice>& designs, const std::string& variant,
              uint64_t shift_samples) {
  amb::golden::MacLayout layout;
  layout.lanes = 1;
  layout.prog_depth = amb::contract::controller_lane_depth(1);
  layout.prog_banks = 2;
  amb::golden::ControllerModel g(layout, amb::golden::ControllerInterpolator::kSumOfAreas, {});
  g.load_program_dir(amb::model::controller_program_dir(designs[0].dir, variant, 1));
  g.clear_states();
  // the HDL's DAC words of each sample (by its tick)
  std::map<uint64_t, std::array<int64_t, 4>> hdl;
  for (const DacWrite& w : run.dac_writes) hdl[w.tick_clock][static_cast<size_t>(w.channel)] = w.word;
  Replay r;
  size_t next = 0;
  for (size_t k = 0; k < run.adc_words.size(); ++k) {
    const uint64_t tick = k * kSampleClocks;
    if (next < run.design_swaps.size() && run.design_swaps[next] + shift_samples * kSampleClocks == tick) {
      // at the sample boundary: the image into the shadow, the swap at once (sample-atomic model)
      g.load_program_shadow_dir(amb::model::controller_program_dir(designs[next + 1].dir, variant, 1));
      g.request_swap();
      ++next;
    }
    const auto& a = run.adc_words[k];
    g.step({a[0], a[1], a[2], a[3]}, {0, 0, 0, 0});
    const auto it = hdl.find(tick);
    if (it == hdl.end()) continue;  // the last sample's writes may fall after the run's end
    ++r.samples;
    if (it->second != g.dac()) {
      if (r.differing == 0) r.first_differing = k;
      ++r.differing;
    }
  }
  return r;
}

TEST(RunupGolden, EverySampleRunsOnThePlannedDesignBitForBit) {
  const Scenario* sc = find_scenario("runup");
  ASSERT_NE(sc, nullptr);
  const auto bundle = amb::model::ModelBundle::load(model_dir());
  speed::SpeedOptions o;
  o.model_dir = model_dir();
  o.scenario = "runup";
  o.duration_s = sc->duration_s;
  o.skip_idle = true;
  o.record = true;
  o.timing = false;
  const speed::SpeedRun run = speed::run_scenario(*bundle, o);  // checks the HDL's banks against the plan
  const std::vector<DesignChoice> designs = bundle->designs(run.variant);
  ASSERT_EQ(designs.size(), 7u);
  ASSERT_EQ(run.design_swaps.size(), designs.size() - 1);  // 0 -> 1000 -> ... -> 6000 rpm
  EXPECT_EQ(run.bank_swap_count, 1 + run.design_swaps.size());
  for (size_t i = 0; i < run.design_swaps.size(); ++i) {
    EXPECT_EQ(run.design_swaps[i] % kSampleClocks, 0u);
    std::printf("design %g rpm from tick %llu (%.5f s)\n", designs[i + 1].speed_rpm,
                static_cast<unsigned long long>(run.design_swaps[i]), seconds_of_clock(run.design_swaps[i]));
  }
  EXPECT_FALSE(run.touchdown);

  const Replay exact = replay(run, designs, run.variant, 0);
  std::printf("golden controller on the planned design schedule: %llu of %llu samples' DAC words differ from the "
              "HDL's (bound 0: bit-exact)\n",
              static_cast<unsigned long long>(exact.differing), static_cast<unsigned long long>(exact.samples));
  EXPECT_GT(exact.samples, 19990u);
  EXPECT_EQ(exact.differing, 0u);

  const Replay late = replay(run, designs, run.variant, 1);
  std::printf("the same with every switch one sample late: %llu samples differ, the first at sample %llu\n",
              static_cast<unsigned long long>(late.differing), static_cast<unsigned long long>(late.first_differing));
  EXPECT_GT(late.differing, 0u);
  EXPECT_EQ(late.first_differing * kSampleClocks, run.design_swaps[0]);
}

}  // namespace
