// One bench job as hil_bench runs it: resolve the command line (bench/request.h), run the closed
// loop(s) with the scheduler (run_once), and build the report JSON (bench/report.h; keys in
// docs/hil_bench.md). The report is filled as the job goes, so a failure leaves a report that says
// what was known and why it stopped (run_bench throws; the caller adds "error" and writes it).
#pragma once

#include <array>
#include <map>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "amb_controller_model.h"
#include "bench/extensions.h"
#include "bench/faults.h"
#include "bench/gain_schedule.h"
#include "bench/metrics.h"
#include "bench/request.h"
#include "bench/scenario.h"
#include "bench/sweep.h"
#include "controller/float_controller.h"
#include "model/bundle.h"
#include "plant/model.h"

namespace amb::bench {

// What the gain schedule of a speed-ramp run did (report key gain_schedule).
struct GainScheduleResult {
  bool present = false;            // a speed-ramp scenario
  bool enabled = false;
  double hysteresis_rpm = 0.0;
  std::vector<double> design_speeds_rpm;
  size_t initial = 0, final_design = 0;
  double ramp_start_rpm = 0.0, ramp_end_rpm = 0.0, ramp_end_s = 0.0;
  uint64_t words_per_stream = 0;
  std::vector<DesignSwap> swaps;   // every planned swap (effect_clock may lie beyond the run's end)
  uint64_t last_tick = 0;          // the run's last sample tick
  bool hdl = false;                // the HDL's own figures below
  uint32_t hdl_bank_swap_count = 0;  // prog_swap_count_o at the end (the start-up load's swap included)
  uint64_t hdl_streamed_words = 0;
  std::vector<uint64_t> hdl_bank_change_ticks;
  double clearance_m = 0.0;        // the retainer bearings' radial clearance
};

struct RunResult {
  RunSpec spec;
  Metrics metrics;
  LoopCounters counters;
  uint64_t clocks = 0;
  double simulated_s = 0.0, wall_s = 0.0;
  std::array<int, kAxes> dac_offsets{};  // float: the HDL-measured latency used per channel
  Trajectory trajectory;
  std::string stop_reason;
  uint64_t csv_rows = 0;
  std::vector<std::pair<std::string, uint64_t>> published_bytes;  // per LCM URL (SignalSink::published_bytes)
  int plant_step_clocks = 0;
  std::string plant_step_method;   // rk4 | transition
  uint64_t dac_hold_clocks_max = 0;
  bool shadow = false;             // shadow_float: HDL DAC words vs the float outputs, same inputs
  double shadow_rms_pu = 0.0, shadow_max_pu = 0.0;
  uint64_t shadow_samples = 0;
  FaultSpec fault;                 // kind kNone: no fault injected
  FaultOutcome fault_outcome;      // after the fault's onset (or the start without one)
  uint64_t fault_altered_samples = 0, fault_altered_dac_writes = 0;
  bool overrun_seen = false;
  double overrun_first_s = 0.0;
  long peak_rss_kb_start = 0, peak_rss_kb_end = 0;
  GainScheduleResult schedule;
  // sweep: the measurement (present when the scenario sweeps)
  bool swept = false;
  SweepOptions sweep_options;
  std::vector<double> sweep_frequencies_hz;
  double sweep_line_amplitude_a = 0.0, sweep_peak_a = 0.0;
  bool sweep_on_emulator = false;  // summed by the HDL emulator (its excitation port, on the DAC's grid)
  std::vector<AxisResponse> responses;
  // unbalance / run-up: the ISO 14839-2 vibration at the bearings
  bool vibration = false;
  double vibration_from_s = 0.0, clearance_m = 0.0;
  std::array<double, 2> vibration_peak_m{}, vibration_peak_time_s{};
};

struct HdlFloatDifference {
  double rms_pu = 0.0, max_pu = 0.0, peak_pu = 0.0;  // sensor one, per sample; peak of the HDL run
  uint64_t samples = 0;
};

// Runs the job described by `request`, filling `report` as it goes. Throws UsageError (bad option
// value or combination), model::ModelError (model files), lcm::LcmError
// (an LCM URL that cannot be opened), OutputError (a file that cannot be written) or
// std::runtime_error. Returns the process exit code for a completed job (0).
// `published_bytes` (optional): per LCM URL, the bytes the last run that published there sent.
int run_bench(const BenchRequest& request, nlohmann::ordered_json& report,
              std::map<std::string, uint64_t>* published_bytes = nullptr);

// The pieces, for tests.
RunResult run_once(const model::ModelBundle& bundle, const Scenario& scenario, const BenchRequest& request,
                   const RunSpec& spec);
HdlFloatDifference compare_trajectories(const Trajectory& hdl, const Trajectory& flt);
// The gain schedule's hysteresis around the midpoint between two design speeds (docs/hil_bench.md, run-up).
inline constexpr double kScheduleHysteresisRpm = 50.0;
// The gain schedule of a speed-ramp run (run_once): the scheduler with the spec's start design and
// the spec's on/off, and, when on, the designs loaded (float systems, HDL images for `lanes`), their
// state layouts checked (model::ModelError) and `hdl_loop` / `float_loop` (either may be null)
// added as followers. Add the scheduler to the Scheduler before the float shadow, and make the
// shadow follow it with float_designs.
class HdlLoop;
class FloatLoop;
struct GainScheduleSetup {
  std::unique_ptr<GainScheduler> scheduler;
  std::vector<std::shared_ptr<const controller::FloatController>> float_designs;
};
GainScheduleSetup make_gain_schedule(const model::ModelBundle& bundle, const RunSpec& spec, int lanes,
                                     verilated::Interpolator interpolator, HdlLoop* hdl_loop, FloatLoop* float_loop);
// After the run: the ticks at which the HDL's samples changed bank must be the planned effect ticks
// up to `last_tick` (returned); throws std::runtime_error naming both lists otherwise.
std::vector<uint64_t> check_hdl_swaps(const GainScheduler& gain, const HdlLoop& hdl, uint64_t last_tick);
}  // namespace amb::bench
