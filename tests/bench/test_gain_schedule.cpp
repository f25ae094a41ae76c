// The gain schedule's rule and its state-layout check (bench/gain_schedule.h; part of bench.scheduler,
// label unit). The run-up itself: bench.runup, bench.runup.golden.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "bench/gain_schedule.h"
#include "plant/model.h"

using namespace amb::bench;

namespace {

GainScheduleRule rule() {
  GainScheduleRule r;
  r.speeds_rpm = {0, 1000, 2000, 3000};
  r.hysteresis_rpm = 50;
  return r;
}

TEST(GainScheduleRule, SwitchesPastTheMidpointPlusTheHysteresisEitherWay) {
  const GainScheduleRule r = rule();
  EXPECT_EQ(r.target(0, 0), 0u);
  EXPECT_EQ(r.target(0, 550), 0u);     // at the midpoint + hysteresis: not yet
  EXPECT_EQ(r.target(0, 550.1), 1u);
  EXPECT_EQ(r.target(1, 500), 1u);     // back below the midpoint, inside the hysteresis: kept
  EXPECT_EQ(r.target(1, 450), 1u);
  EXPECT_EQ(r.target(1, 449.9), 0u);
  EXPECT_EQ(r.target(0, 2600), 3u);    // a fast ramp skips designs
  EXPECT_EQ(r.target(3, 100), 0u);
  EXPECT_EQ(r.target(3, 1e6), 3u);     // beyond the last design: the last
  EXPECT_EQ(r.target(0, -1e6), 0u);
}

TEST(GainScheduleRule, NoChatterAroundAMidpoint) {
  const GainScheduleRule r = rule();
  for (size_t start : {size_t{1}, size_t{2}}) {  // the design below or above the 1500 rpm midpoint
    size_t active = start, changes = 0;
    for (int k = 0; k < 1000; ++k) {  // a speed wandering +-40 rpm around the midpoint
      const double v = 1500.0 + 40.0 * ((k * 7919) % 201 - 100) / 100.0;
      const size_t t = r.target(active, v);
      changes += t != active;
      active = t;
    }
    EXPECT_EQ(changes, 0u);
    EXPECT_EQ(r.target(active, 1551.0), 2u);  // past the band it does switch
    EXPECT_EQ(r.target(active, 1449.0), 1u);
  }
}

TEST(GainScheduleLayout, DifferentStatesAreRefusedNamingTheDesignAndTheState) {
  const std::vector<DesignChoice> designs = {{0, "a"}, {1000, "b"}};
  EXPECT_NO_THROW(check_same_state_layout("v", designs, {{"x.0", "x.1"}, {"x.0", "x.1"}}, {{1, 0.5}, {1, 0.5}}));
  try {
    check_same_state_layout("v", designs, {{"x.0", "x.1"}, {"x.0", "y.1"}}, {});
    FAIL() << "no error";
  } catch (const amb::model::ModelError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("v designed at 1000 rpm: state 1 is y.1, in the 0 rpm design x.1"), std::string::npos) << m;
    EXPECT_NE(m.find("--schedule off"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos);
  }
  EXPECT_THROW(check_same_state_layout("v", designs, {{"x.0", "x.1"}, {"x.0"}}, {}), amb::model::ModelError);
  try {
    check_same_state_layout("v", designs, {{"x.0", "x.1"}, {"x.0", "x.1"}}, {{1, 0.5}, {1, 0.25}});
    FAIL() << "no error";
  } catch (const amb::model::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("state 1 has another Q1.22 scale"), std::string::npos) << e.what();
  }
}

TEST(GainScheduler, RefusesABadSetUp) {
  EXPECT_THROW(GainScheduler(rule(), 4, true, 4096), std::invalid_argument);
  GainScheduleRule down = rule();
  down.speeds_rpm = {1000, 0};
  EXPECT_THROW(GainScheduler(down, 0, true, 4096), std::invalid_argument);
  EXPECT_THROW(GainScheduler(rule(), 0, true, 0), std::invalid_argument);
}

}  // namespace
