// Resolving a hil_bench command line: the scenario with its overrides, every option checked
// (UsageError, one line naming the option and the fix), the model loaded, and the closed-loop
// runs the job consists of (which variant, compensation, design folder, outputs). The report gets
// the job's keys (docs/hil_bench.md) as they are known, so a failure leaves what was resolved.
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "amb_controller_model.h"
#include "bench/faults.h"
#include "bench/gain_schedule.h"
#include "bench/scenario.h"
#include "bench/sweep.h"
#include "model/bundle.h"
#include "plant/model.h"

namespace amb::bench {

// The limits of the command line's numbers (checked here; hil_bench declares them in --help and
// --help-json from these).
inline constexpr double kMaxDurationS = 60.0;     // 6e9 clocks: several minutes; beyond it use several runs
inline constexpr double kMaxSpeedRpm = 30000.0;   // 500 Hz: past the 3rd bending mode; the model's validity ends
inline constexpr double kMaxForcePu = 2.0;        // --force within +-
inline constexpr double kMaxReferencePu = 0.9;    // --reference within +- (the air gap is 1 pu)
inline constexpr double kMaxLcmRateHz = 20000.0;  // --lcm-rate: at most one message a sample

// A bad option value or combination, found after the command line was parsed (one line).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The command line, before it is checked against the model.
struct BenchRequest {
  std::string model_dir;
  std::string scenario;
  std::string controller;          // "" (scenario default), a variant, "float" or "float:VARIANT"
  std::string design_speed = "auto";  // --design-speed: "auto" (nearest design to the speed) or rpm
  std::string schedule;            // --schedule on|off: gain scheduling over speed ("" = the scenario's)
  std::string compensation;        // "" (scenario default), "on", "off"
  std::optional<double> duration_s, speed_rpm;
  std::optional<double> force_pu, reference_pu;  // override the scenario's step force / reference step
  std::optional<uint64_t> seed;
  std::optional<int> plant_step_clocks;  // the plant's integration step (default: bench_plant.json)
  std::string plant_method;        // --plant-method: "" (bench_plant.json), "rk4", "transition"
  std::string touchdown;           // "" (scenario default), "on", "off"
  std::string interpolator = "sum_of_areas";
  std::string plant_model = "reduced";  // --plant reduced|full|emulator (plant.json | plant_full.json | the HDL emulator)
  std::string noise;               // --noise on|off: process and measurement noise of the plant ("" = on)
  bool compare_float = false;
  bool csv_words = false;          // --csv-words: the ADC and DAC words as CSV columns (SignalSink::use_words)
  bool skip_idle = false;
  int lanes = 1;                   // MAC lanes of the HDL controller (AmbControllerModel::has_build)
  bool realtime = false;
  bool progress = false;
  std::string csv, trace;
  std::string report, lcm_log;     // --report, --lcm-log as given (main writes them; checked here with the others)
  std::vector<std::string> lcm_urls;  // --lcm URL and --lcm-log FILE (as file:// URLs)
  double lcm_rate_hz = 1000.0;
  // Faults (bench/faults.h): --fault KIND [--fault-time S] [--fault-axis N] [--fault-value V].
  std::string fault;                  // "" none, else a fault_names() entry
  std::optional<double> fault_time_s, fault_value;
  std::optional<int> fault_axis;
  std::string on_overrun = "continue";  // --on-overrun continue|stop
  // The sweep scenario's measurement (bench/sweep.h): --sweep-axes, --sweep-periods,
  // --sweep-period-samples, --sweep-amplitude (another scenario: an error).
  std::optional<std::string> sweep_axes;
  std::optional<int> sweep_periods, sweep_period_samples;
  std::optional<double> sweep_amplitude_pu;
};

// One closed-loop run, resolved.
struct RunSpec {
  std::string label;               // "" for a single run, "compensated" / "uncompensated"
  std::string implementation;      // "hdl" | "float"
  std::string variant;
  bool compensation = false;
  std::string controller_dir;      // the design's folder: model_dir, or model_dir/controller_schedule/<rpm>
  double design_speed_rpm = 0.0;   // the speed that design was made for (a run-up: at the start)
  bool gain_schedule = false;      // a speed-ramp scenario: switch designs with the speed (bench/gain_schedule.h)
  std::string csv, trace;
  std::vector<std::string> lcm_urls;  // the last one writes --lcm-log (into its temporary file) when that is given
  std::string lcm_log;             // --lcm-log as given, for the report
  bool keep_trajectory = false;
  bool shadow_float = false;       // the float controller as an open-loop shadow (bench/shadow.h)
  bool progress = false;
};

// The job of a command line.
struct Job {
  Scenario scenario;               // with the command line's overrides (step force, reference, sweep length)
  std::shared_ptr<const model::ModelBundle> model;  // the model folder, loaded once for every run
  std::vector<RunSpec> runs;       // one, or the paired scenario's two
};

// Checks `request`, loads the model bundle and lists the runs; writes the job's keys into `report`.
// Throws UsageError or model::ModelError.
Job resolve_request(const BenchRequest& request, nlohmann::ordered_json& report);

// The sweep's options from the command line (defaults of SweepOptions for what it leaves out).
// Throws UsageError for a value that does not work.
SweepOptions sweep_options(const BenchRequest& request);

// The controller designs of the speed schedule: ModelBundle::designs (model/bundle.h).
// The design of `variant` for a rotor at `speed_rpm`: `design_speed` "auto" takes the variant's
// design speed nearest to it (the lower one on a tie), a number the design at exactly that speed.
// Throws UsageError (no such design speed for the variant) or model::ModelError (bad schedule.json).
DesignChoice choose_design(const model::ModelBundle& bundle, const std::string& variant, double speed_rpm,
                           const std::string& design_speed);
// --interpolator NAME (UsageError for another name).
verilated::Interpolator interpolator_of(const std::string& name);
// The fault of the command line (kind kNone without --fault), defaults filled in.
FaultSpec request_fault(const BenchRequest& request, const Scenario& scenario);
// An on|off option: `fallback` when empty, UsageError for another value.
bool on_off(const std::string& option, const std::string& value, bool fallback);
// "path/run.csv" -> "path/run.uncompensated.csv" (the second run's outputs).
std::string with_suffix(const std::string& path, const std::string& label);

}  // namespace amb::bench
