#include "bench/scenario.h"

namespace amb::bench {

namespace {

// Shared choices:
// - event at 5 ms: 100 samples of the rotor held at the centre before the step, so the plots
//   show the baseline (and the observer has settled from its zero start, which takes < 1 ms);
// - default durations of 0.15 s: the integral action's time constant is ~0.03-0.04 s
//   (config/controller.toml integral_time_s), so 145 ms after the step the responses have
//   settled, and a run of 15 M clocks takes about a second in a Release build;
// - flexible_balanced is "the second controller" of the paper's Figs. 6-7 (8 flexible modes,
//   regulator (19), balanced weights); flexible_compensated has the same weights with the force
//   as its control input, so `compensation` compares like with like.
std::vector<Scenario> make() {
  std::vector<Scenario> s;
  {
    Scenario c;
    c.name = "step";
    c.summary = "0.6 pu reference step in x at sensor one (paper, section VII, first test)";
    c.variant = "flexible_balanced";
    c.duration_s = 0.15;
    c.event_time_s = 0.005;
    c.reference_step_pu = 0.6;   // the paper's step
    // 0.6 pu (0.3 mm) at sensor one with sensor two held at 0 tilts the rotor to 0.565 pu at
    // bearing A, beyond the retainer clearance (0.25 mm = 0.5 pu, config/bench_plant.toml); the
    // paper's simulated plant has no retainers, so this test runs without them (the report says
    // so in touchdown_bearings; --touchdown on puts them back).
    c.touchdown_bearings = false;
    c.paper = "Figs. 5-6: sensor-one position and modal weighting factors after a 0.6 pu step";
    s.push_back(c);
  }
  {
    Scenario c;
    c.name = "disturbance";
    c.summary = "0.6 pu step force through bearing A (node 5), flexible controller (section VII, Fig. 6)";
    c.variant = "flexible_balanced";
    c.duration_s = 0.15;
    c.event_time_s = 0.005;
    c.disturbance_pu = 0.6;      // the paper's step disturbance for the flexible controller
    c.paper = "Fig. 6: the flexible controller holds a 0.6 pu step disturbance";
    s.push_back(c);
  }
  {
    Scenario c;
    c.name = "rigid";
    c.summary = "rigid-body controller, 40 % of the 0.6 pu step force (section VII, Fig. 5)";
    c.variant = "rigid";
    c.duration_s = 0.15;
    c.event_time_s = 0.005;
    c.disturbance_pu = 0.24;     // "40 % of the force applied when testing the other controller"
    c.paper = "Fig. 5: the rigid controller tolerates only 40 % of the flexible one's disturbance";
    s.push_back(c);
  }
  {
    Scenario c;
    c.name = "compensation";
    c.summary = "0.66 pu step force, flexible controller with and without the nonlinearity compensation (Fig. 7)";
    c.variant = "flexible_compensated";
    c.compensation = true;
    c.uncompensated_variant = "flexible_balanced";
    c.duration_s = 0.15;
    c.event_time_s = 0.005;
    c.disturbance_pu = 0.66;     // Fig. 7's disturbance
    c.paper = "Fig. 7: the compensated loop deviates less than the uncompensated one at 0.66 pu";
    s.push_back(c);
  }
  {
    Scenario c;
    c.name = "unbalance";
    c.summary = "rotor at 6000 rpm with the unbalance of config/bench_plant.toml (beyond the paper)";
    c.variant = "flexible_balanced";
    // 6000 rpm = 100 Hz: twice the G2.5 reference speed of bench_plant.toml's unbalance, so the
    // unbalance force is 4x its 3000 rpm value (~0.13 pu in all), and about half the first bending
    // mode (193.6 Hz). hil_bench runs the design of config/controller.toml [schedule] nearest the
    // speed (--design-speed auto: the 6000 rpm design, gyroscopics in its model); the standstill
    // design (--design-speed 0) loses the 2nd bending mode's backward whirl here and touches down
    // at 0.243 s (docs/guarantees.md, "Soak benchmark").
    c.speed_rpm = 6000.0;
    c.duration_s = 0.2;          // 20 revolutions: the synchronous response has settled
    c.vibration_from_s = 0.1;    // the second half: the steady synchronous orbit (10 revolutions)
    c.paper = "not in the paper (its tests run at standstill)";
    s.push_back(c);
  }
  {
    Scenario c;
    c.name = "runup";
    c.summary = "run-up from 0 to 6000 rpm with the unbalance of config/bench_plant.toml, gain-scheduled controller (beyond the paper)";
    c.variant = "flexible_balanced";
    c.speed_rpm = 6000.0;        // the end speed (--speed): the top of config/controller.toml [schedule]
    c.speed_ramp = true;
    c.gain_schedule = true;
    // 1 s: 6000 rpm/s (100 Hz/s), so the rotor spends 1/6 s in each 1000 rpm design band: over
    // four times the integral action's 0.03-0.04 s time constant (config/controller.toml), so the
    // loop settles between two swaps; the ramp's speed step per sample is 0.3 rpm. And 1e8 clocks
    // take ~10 s of wall time with --skip-idle on this machine.
    c.duration_s = 1.0;
    c.vibration_from_s = 0.0;    // every speed of the ramp is an operating speed
    c.paper = "not in the paper (its tests run at standstill)";
    s.push_back(c);
  }
  {
    Scenario c;
    c.name = "sweep";
    c.summary = "multisine current at the plant input, one bearing axis at a time: input sensitivity S(f), ISO 14839-3 zone (beyond the paper)";
    c.variant = "flexible_balanced";
    c.sweep = true;
    // 4 axes x (1 transient + 8 averaged) periods of 4096 samples (0.2048 s): 7.4 s simulated.
    c.duration_s = 4 * 9 * 4096 * 50e-6;
    c.paper = "not in the paper (it shows step responses); ISO 14839-3 commissioning";
    s.push_back(c);
  }
  return s;
}

}  // namespace

const std::vector<Scenario>& scenarios() {
  static const std::vector<Scenario> all = make();
  return all;
}

const Scenario* find_scenario(const std::string& name) {
  for (const Scenario& s : scenarios())
    if (s.name == name) return &s;
  return nullptr;
}

std::vector<std::string> scenario_list() {
  std::vector<std::string> names;
  for (const Scenario& s : scenarios()) names.push_back(s.name);
  return names;
}

std::string scenario_names() {
  std::string out;
  for (const Scenario& s : scenarios()) out += (out.empty() ? "" : ", ") + s.name;
  return out;
}

}  // namespace amb::bench
