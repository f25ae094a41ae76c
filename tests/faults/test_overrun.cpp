// faults.overrun: --on-overrun with a controller that overruns. The bench's real programs fit
// the 5000-clock period (a 4096-word program RAM at one MAC a clock), so no Verilated run can
// overrun; the HDL's own overrun counting (a late tick counted and skipped, never mixed) is tested
// in tests/hdl_controller (ControllerOverrun). Here a controller whose counter reports an overrun
// at a chosen sample checks what the bench does with it: continue counts and reports the first
// one, stop ends the run at the next sample instant with "stopped" saying why.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "bench/faults.h"
#include "bench/scheduler.h"
#include "model/plant_model.h"
#include "plant/model.h"
#include "plant/plant.h"

namespace amb::bench {
namespace {

const plant::PlantModel& model() {
  static const plant::PlantModel m = [] {
    const char* env = std::getenv("AMB_MODEL_DIR");
    return model::load_plant_model(env && *env ? env : AMB_MODEL_DIR);
  }();
  return m;
}

// Writes nothing; from edge `overrun_edge` on its counter says one tick was dropped.
class OverrunningLoop final : public LoopController {
 public:
  explicit OverrunningLoop(uint64_t overrun_edge) : overrun_edge_(overrun_edge) {}
  std::string implementation() const override { return "fake"; }
  std::string variant() const override { return "fake"; }
  bool compensation() const override { return false; }
  bool quantised_dac() const override { return false; }
  void set_adc_words(const plant::Words&) override {}
  void set_reference_pu(int, double) override {}
  void enable() override {}
  void run(uint64_t clocks, std::vector<DacWrite>&) override { edge_ += clocks; }
  LoopCounters counters() const override {
    LoopCounters c;
    c.samples = edge_ / kSampleClocks;
    c.overruns = edge_ > overrun_edge_ ? 1 : 0;
    return c;
  }

 private:
  uint64_t overrun_edge_, edge_ = 0;
};

struct Outcome {
  bool seen;
  double first_s;
  uint64_t clock;
  std::string stop;
};

Outcome run_with(bool stop, uint64_t overrun_edge, uint64_t clocks) {
  plant::Plant plant(model());
  OverrunningLoop loop(overrun_edge);
  Scheduler s(model(), plant, loop);
  OverrunWatch watch(stop);
  s.add(watch);
  s.run(clocks);
  return {watch.seen(), watch.first_s(), s.clock(), s.stop_reason()};
}

TEST(OnOverrun, ContinueCountsAndRunsToTheEnd) {
  const Outcome o = run_with(false, 52'000, 200'000);
  std::printf("continue: seen %d, first at %g s, ran to clock %llu, stop '%s'\n", o.seen, o.first_s,
              static_cast<unsigned long long>(o.clock), o.stop.c_str());
  EXPECT_TRUE(o.seen);
  EXPECT_DOUBLE_EQ(o.first_s, seconds_of_clock(55'000));  // the first sample instant that saw it
  EXPECT_EQ(o.clock, 200'000u);
  EXPECT_TRUE(o.stop.empty());
}

TEST(OnOverrun, StopEndsTheRunAtTheNextSampleInstant) {
  const Outcome o = run_with(true, 52'000, 200'000);
  std::printf("stop: seen %d, first at %g s, stopped at clock %llu: '%s'\n", o.seen, o.first_s,
              static_cast<unsigned long long>(o.clock), o.stop.c_str());
  EXPECT_TRUE(o.seen);
  EXPECT_EQ(o.clock, 55'000u);
  EXPECT_NE(o.stop.find("overrun"), std::string::npos);
  EXPECT_NE(o.stop.find("--on-overrun stop"), std::string::npos);
}

TEST(OnOverrun, NoOverrunNoStop) {
  const Outcome o = run_with(true, ~uint64_t{0}, 100'000);
  EXPECT_FALSE(o.seen);
  EXPECT_EQ(o.clock, 100'000u);
  EXPECT_TRUE(o.stop.empty());
  std::printf("tried 3 overrun cases\n");
}

}  // namespace
}  // namespace amb::bench
