#include "speed_common.h"

#include <algorithm>
#include <chrono>
#include <stdexcept>

#include "bench/extensions.h"
#include "bench/hdl_loop.h"
#include "bench/metrics.h"
#include "bench/run.h"
#include "bench/scenario.h"
#include "plant/plant.h"

namespace amb::bench::speed {

namespace {

// Keeps every DAC write and the ADC words the controller latches at each sample instant (the
// scheduler presents plant.adc_words() right after the on_sample extensions, with the plant
// unchanged in between, so these are the words the tick latches).
class Recorder final : public Extension {
 public:
  explicit Recorder(SpeedRun& run) : run_(run) {}
  unsigned events() const override { return kSample | kDacWrite; }
  void on_sample(const Scheduler& s, const SampleEvent&) override {
    const plant::Words& w = s.plant().adc_words();
    run_.adc_words.push_back({w[0], w[1], w[2], w[3]});
  }
  void on_dac_write(const Scheduler&, const DacWrite& w) override { run_.dac_writes.push_back(w); }

 private:
  SpeedRun& run_;
};

}  // namespace

SpeedRun run_scenario(const model::ModelBundle& bundle, const SpeedOptions& opt) {
  const plant::PlantModel& model = bundle.plant();
  const Scenario* sc = find_scenario(opt.scenario);
  if (!sc) throw std::invalid_argument("no scenario " + opt.scenario + " (choose one of " + scenario_names() + ")");
  SpeedRun run;
  // As run_bench: a paired scenario's halves are (variant, on) and (uncompensated_variant, off).
  const bool paired = !sc->uncompensated_variant.empty();
  run.variant = (paired && !opt.compensation_run) ? sc->uncompensated_variant : sc->variant;
  run.compensation = paired ? opt.compensation_run : sc->compensation;

  plant::PlantOptions po = model.defaults;
  po.speed_rpm = sc->speed_ramp ? 0.0 : sc->speed_rpm;  // a run-up starts at rest
  po.touchdown = sc->touchdown_bearings;
  if (opt.plant_step_clocks > 0) po.step_clocks = opt.plant_step_clocks;
  if (!opt.plant_method.empty() && !plant::parse_step_method(opt.plant_method, &po.step_method))
    throw std::invalid_argument("plant method " + opt.plant_method + ": must be rk4 or transition");
  plant::Plant plant(model, po);

  // A run-up (speed ramp): the design for 0 rpm at start, and the gain schedule as hil_bench runs it.
  RunSpec spec;
  spec.implementation = "hdl";
  spec.variant = run.variant;
  spec.compensation = run.compensation;
  if (sc->speed_ramp) {
    const DesignChoice start = choose_design(bundle, run.variant, 0.0, "auto");
    spec.controller_dir = start.dir;
    spec.design_speed_rpm = start.speed_rpm;
    spec.gain_schedule = sc->gain_schedule;
  }

  HdlLoopOptions o;
  o.program = bundle.controller_program(run.variant, opt.lanes, spec.controller_dir);
  o.table_dir = bundle.interp_dir();
  o.variant = run.variant;
  o.compensation = run.compensation;
  o.skip_idle = opt.skip_idle;
  o.lanes = opt.lanes;
  HdlLoop loop(o);

  GainScheduleSetup gain;
  if (sc->speed_ramp)
    gain = make_gain_schedule(bundle, spec, opt.lanes, verilated::Interpolator::kSumOfAreas, &loop, nullptr);

  Scheduler scheduler(model, plant, loop);
  scheduler.enable_timing(opt.timing);
  const uint64_t clocks = sample_clock_at_or_after(opt.duration_s);
  if (sc->speed_ramp) {
    scheduler.schedule_speed_ramp(0.0, sc->speed_rpm, opt.duration_s);
    scheduler.add(*gain.scheduler);
  }
  const bool has_event = sc->reference_step_pu != 0.0 || sc->disturbance_pu != 0.0;
  const uint64_t event_clock = has_event ? sample_clock_at_or_after(sc->event_time_s) : 0;
  if (sc->reference_step_pu != 0.0)
    scheduler.schedule_reference(sc->event_time_s, sc->reference_axis, sc->reference_step_pu);
  if (sc->disturbance_pu != 0.0)
    scheduler.schedule_disturbance(sc->event_time_s, sc->disturbance_pu * model.force_base_n, 0.0);

  // The sweep's excitation (short periods, so that a run of a few hundred samples crosses an axis
  // change: 256-sample periods, one transient and two averaged: 768 samples an axis).
  std::unique_ptr<Sweep> sweep;
  if (sc->sweep) {
    SweepOptions so;
    so.period_samples = 256;
    so.periods = 2;
    so.axes = {3, 0};
    sweep = std::make_unique<Sweep>(so, model.current_base_a);
    scheduler.set_excitation(sweep.get());
    scheduler.add(*sweep);
  }

  MetricsOptions mo;
  mo.event_clock = event_clock;
  mo.reference_step_pu = sc->reference_step_pu;
  mo.run_clocks = clocks;
  mo.final_window_clocks = (clocks - std::min(clocks, event_clock)) / 2 / kSampleClocks * kSampleClocks;
  MetricsExtension metrics(mo);
  scheduler.add(metrics);
  SignalSink sink;  // no outputs: the per-sample signal work hil_bench does anyway
  scheduler.add(sink);
  Recorder recorder(run);
  if (opt.record) {
    run.dac_writes.reserve(clocks / kSampleClocks * kAxes + 16);
    run.adc_words.reserve(clocks / kSampleClocks + 2);
    scheduler.add(recorder);
  }

  const auto t0 = std::chrono::steady_clock::now();
  scheduler.run(clocks);
  run.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  run.clocks = scheduler.clock();
  run.timing = scheduler.timing();
  run.counters = scheduler.counters();
  const Metrics& m = metrics.metrics();
  run.peak_error_pu = m.sensor1_peak_error_pu;
  run.stable = m.stable;
  run.touchdown = m.touchdown;
  run.plant_fallback_steps = plant.rk4_fallback_steps();
  if (gain.scheduler) {
    run.design_swaps = check_hdl_swaps(*gain.scheduler, loop, run.clocks / kSampleClocks * kSampleClocks);
    run.bank_swap_count = loop.bank_swap_count();
  }
  return run;
}

}  // namespace amb::bench::speed
