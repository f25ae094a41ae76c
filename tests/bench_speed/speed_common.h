// The HDL-in-the-loop run of one scenario as hil_bench runs it (run_once: the plant's options, the
// scenario's step, the metrics and signal extensions), with a recorder of every DAC write and of
// the ADC words each sample latched, and the scheduler's timing. Shared by the speed benchmark
// (hil_bench_speed) and the equivalence tests (bench_speed_tests).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "bench/scheduler.h"
#include "model/bundle.h"
#include "plant/model.h"

namespace amb::bench::speed {

struct SpeedOptions {
  std::string model_dir;
  std::string scenario = "disturbance";
  double duration_s = 0.1;
  bool skip_idle = true;
  int lanes = 1;
  int plant_step_clocks = 0;        // 0: the model's default (bench_plant.json, 500)
  std::string plant_method;         // "": the model's default (bench_plant.json); "rk4" | "transition"
  bool compensation_run = true;     // paired scenario: the compensated half (false: the uncompensated)
  bool record = false;              // keep the DAC writes and ADC words (equivalence, Icarus peer)
  bool timing = true;               // Scheduler::enable_timing
};

struct SpeedRun {
  uint64_t clocks = 0;
  double wall_s = 0.0;              // Scheduler::run
  SchedulerTiming timing;
  LoopCounters counters;
  std::vector<DacWrite> dac_writes;                 // record: every DAC register write
  std::vector<std::array<int32_t, kAxes>> adc_words;  // record: the ADC words of sample k
  std::string variant;
  bool compensation = false;
  double peak_error_pu = 0.0;       // metrics: sensor one
  bool stable = false, touchdown = false;
  uint64_t plant_fallback_steps = 0;  // transition method: steps taken by RK4 near the retainers
  std::vector<uint64_t> design_swaps;  // a run-up: the ticks at which the HDL changed design (checked)
  uint32_t bank_swap_count = 0;        // a run-up: the HDL's swap counter at the end
};

// `bundle`: the model folder options.model_dir, loaded (model::ModelBundle::load).
SpeedRun run_scenario(const model::ModelBundle& bundle, const SpeedOptions& options);

}  // namespace amb::bench::speed
