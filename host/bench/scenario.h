// The bench's scenarios: the paper's tests (section VII) and one beyond it. Each value carries its
// reason here (the bench has no TOML reader in C++, so the table lives in scenario.cpp rather than
// in a config file); `hil_bench --list-scenarios` prints them.
#pragma once

#include <string>
#include <vector>

namespace amb::bench {

struct Scenario {
  std::string name;
  std::string summary;
  std::string variant;            // default controller variant (controller.json)
  bool compensation = false;      // inverse nonlinearity compensation of that variant
  double duration_s = 0.1;        // default simulated time
  double event_time_s = 0.0;      // when the step (reference or disturbance) is applied
  int reference_axis = 0;         // sensor axis of the reference step (0 = sensor one, x)
  double reference_step_pu = 0.0;  // reference step, pu of the air gap (0: none)
  double disturbance_pu = 0.0;    // step force through bearing A (node 5), x, pu of 1 pu force
  double speed_rpm = 0.0;         // rotor speed (the plant's unbalance acts when it turns); a ramp's end speed
  // Run-up: the speed ramps linearly from 0 at t = 0 to speed_rpm at the end of the run, set at
  // every sample instant (Scheduler::schedule_speed_ramp); the controller design at start is the
  // one for 0 rpm (--design-speed auto).
  bool speed_ramp = false;
  // Gain scheduling over speed (bench/gain_schedule.h) by default (--schedule on|off overrides).
  bool gain_schedule = false;
  bool touchdown_bearings = true;  // the plant's retainer bearings
  // A commissioning sweep (bench/sweep.h): the run's length follows from the sweep's periods.
  bool sweep = false;
  // ISO 14839-2 vibration zones of the bearings from this time on (< 0: not classified).
  double vibration_from_s = -1.0;
  // `compensation`: a second run with this variant and the compensation off, in the same report.
  std::string uncompensated_variant;
  std::string paper;              // what the paper shows for it
};

const std::vector<Scenario>& scenarios();
// nullptr when there is no scenario of that name.
const Scenario* find_scenario(const std::string& name);
std::string scenario_names();   // "step, disturbance, ..." for messages
std::vector<std::string> scenario_list();  // the names, in order

}  // namespace amb::bench
