#include "bench/run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <memory>

#include "bench/emulator_plant.h"
#include "bench/float_loop.h"
#include "bench/format.h"
#include "bench/hdl_loop.h"
#include "bench/output_file.h"
#include "bench/report.h"
#include "bench/shadow.h"
#include "controller/float_controller.h"
#include "plant/plant.h"

namespace amb::bench {

namespace {

// The problem of an FST file the trace writer closed, or "" when it is whole. The FST writer
// (Verilator's fstapi) reports no failed write, so a full disk left a cut file and exit 0: its
// blocks (a type byte, then a big-endian length that counts itself) must tile the file exactly,
// from the header block to the geometry and hierarchy blocks written last, none left marked as
// being written (FST_BL_SKIP).
std::string fst_problem(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return "cannot be read back";
  const uint64_t size = static_cast<uint64_t>(in.tellg());
  in.seekg(0);
  bool header = false, geometry = false, hierarchy = false;
  for (uint64_t pos = 0; pos < size;) {
    unsigned char b[9];
    if (size - pos < 9 || !in.read(reinterpret_cast<char*>(b), 9)) return "is cut off (a block's head is missing)";
    uint64_t length = 0;
    for (int i = 1; i < 9; ++i) length = length << 8 | b[i];
    if (length < 8 || length > size - pos - 1) return "is cut off (a block runs past the end)";
    if (pos == 0 && b[0] != 0) return "does not start with an FST header";
    if (b[0] == 255) return "holds a block that was never finished";
    header = header || b[0] == 0;
    geometry = geometry || b[0] == 3;
    hierarchy = hierarchy || b[0] == 4 || b[0] == 6 || b[0] == 7;
    pos += 1 + length;
    in.seekg(static_cast<std::streamoff>(pos));
  }
  if (!header || !geometry || !hierarchy) return "is incomplete (no header, geometry or hierarchy block)";
  return "";
}

using ojson = nlohmann::ordered_json;

// The steady-state figures average the last 20 ms (400 samples, > 10 periods of the slowest
// closed-loop rigid-body mode), or the second half of the time after the event if that is shorter.
constexpr double kFinalWindowS = 0.02;

controller::InverseMethod inverse_of(verilated::Interpolator i) {
  return i == verilated::Interpolator::kQuadratic ? controller::InverseMethod::kQuadratic
                                                   : controller::InverseMethod::kSumOfAreas;
}

// The float controller of the run's design (its controller.json; the inverse tables of the model folder).
controller::FloatController float_controller(const model::ModelBundle& bundle, const RunSpec& spec,
                                             verilated::Interpolator interp) {
  const controller::ControllerSystem& system = bundle.system(spec.variant, spec.controller_dir);
  std::optional<controller::InverseTable> inverse;
  if (system.compensated()) inverse.emplace(bundle.inverse_table(inverse_of(interp)));
  return controller::FloatController(system, std::move(inverse));
}

}  // namespace

GainScheduleSetup make_gain_schedule(const model::ModelBundle& bundle, const RunSpec& spec, int lanes,
                                     verilated::Interpolator interp, HdlLoop* hdl_loop, FloatLoop* float_loop) {
  GainScheduleSetup out;
  const std::vector<DesignChoice>& designs = bundle.designs(spec.variant);
  GainScheduleRule rule;
  rule.hysteresis_rpm = kScheduleHysteresisRpm;
  size_t initial = designs.size();
  for (size_t i = 0; i < designs.size(); ++i) {
    rule.speeds_rpm.push_back(designs[i].speed_rpm);
    if (designs[i].speed_rpm == spec.design_speed_rpm) initial = i;
  }
  if (initial == designs.size())
    throw std::logic_error("make_gain_schedule: the start design (" + fmt(spec.design_speed_rpm) +
                           " rpm) is not in the schedule");
  const uint64_t words = static_cast<uint64_t>(lanes) * contract::controller_lane_depth(lanes);
  out.scheduler = std::make_unique<GainScheduler>(rule, initial, spec.gain_schedule, words);
  if (!spec.gain_schedule) return out;
  std::vector<std::vector<std::string>> states;
  std::vector<std::vector<double>> scales;
  for (const DesignChoice& d : designs) {
    RunSpec ds = spec;
    ds.controller_dir = d.dir;
    auto fc = std::make_shared<controller::FloatController>(float_controller(bundle, ds, interp));
    fc->set_compensation(spec.compensation);
    states.push_back(fc->system().states);
    scales.push_back(bundle.state_scale(spec.variant, d.dir));
    out.float_designs.push_back(fc);
  }
  check_same_state_layout(spec.variant, designs, states, scales);
  if (hdl_loop) {
    std::vector<std::shared_ptr<const ProgramImage>> images;
    std::vector<std::vector<std::string>> image_states;
    for (const DesignChoice& d : designs) {
      images.push_back(bundle.controller_program(spec.variant, lanes, d.dir));
      image_states.push_back(images.back()->states);
    }
    check_same_state_layout(spec.variant, designs, image_states, {});
    hdl_loop->set_design_images(std::move(images));
    out.scheduler->add_follower(*hdl_loop);
  }
  if (float_loop) {
    std::vector<FloatDesign> fds;
    for (size_t i = 0; i < designs.size(); ++i)
      fds.push_back({out.float_designs[i],
                     measure_hdl_dac_offsets(bundle, spec.variant, spec.compensation, interp, designs[i].dir)});
    float_loop->set_designs(std::move(fds));
    out.scheduler->add_follower(*float_loop);
  }
  return out;
}

std::vector<uint64_t> check_hdl_swaps(const GainScheduler& gain, const HdlLoop& hdl, uint64_t last_tick) {
  std::vector<uint64_t> planned;
  for (const DesignSwap& w : gain.swaps())
    if (w.effect_clock <= last_tick) planned.push_back(w.effect_clock);
  if (planned != hdl.bank_change_ticks()) {
    std::string a, b;
    for (uint64_t t : planned) a += (a.empty() ? "" : ", ") + std::to_string(t);
    for (uint64_t t : hdl.bank_change_ticks()) b += (b.empty() ? "" : ", ") + std::to_string(t);
    throw std::runtime_error("gain schedule: the HDL's samples changed program bank at clocks [" + b +
                             "], the schedule planned [" + a + "]");
  }
  return planned;
}

RunResult run_once(const model::ModelBundle& bundle, const Scenario& scenario, const BenchRequest& request,
                   const RunSpec& spec) {
  const plant::PlantModel& model = bundle.plant();
  RunResult result;
  result.spec = spec;

  plant::PlantOptions po = model.defaults;
  if (request.seed) po.seed = *request.seed;
  // A speed ramp (run-up) starts at 0 rpm and ends at the scenario's (or --speed's) speed.
  const double end_speed_rpm = request.speed_rpm.value_or(scenario.speed_rpm);
  po.speed_rpm = scenario.speed_ramp ? 0.0 : end_speed_rpm;
  po.touchdown = on_off("--touchdown", request.touchdown, scenario.touchdown_bearings);
  if (request.plant_step_clocks) po.step_clocks = *request.plant_step_clocks;
  if (!on_off("--noise", request.noise, true)) {
    po.process_force_std_n = 0.0;
    po.measurement_std_m = 0.0;
  }
  const bool emulator = request.plant_model == "emulator";
  // --plant emulator: the retainer bearings only watch (Plant::use_external): the emulator has no contact force
  if (!request.plant_method.empty() && !plant::parse_step_method(request.plant_method, &po.step_method))
    throw UsageError("--plant-method " + request.plant_method + ": must be rk4 or transition");
  if (scenario.speed_ramp && po.step_method == plant::StepMethod::kTransition)
    throw UsageError("--plant-method transition: " + scenario.name +
                     " changes the speed every sample and the transition step computes its matrices anew for every "
                     "speed; use --plant-method rk4");
  std::unique_ptr<plant::Plant> plant_ptr;
  try {
    plant_ptr = std::make_unique<plant::Plant>(model, po);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string(e.what()) + " (from --plant-step / --speed / --touchdown)");
  }
  plant::Plant& plant = *plant_ptr;

  const verilated::Interpolator interp = interpolator_of(request.interpolator);
  // --trace: the FST file is written with seeks into a temporary file beside the target, put in
  // place after the controller (which closes it) is gone; declared before the loop so that a run
  // that throws closes the trace first and then removes the temporary file.
  std::unique_ptr<OutputFile> trace_out;
  if (!spec.trace.empty()) trace_out = std::make_unique<OutputFile>("--trace", spec.trace, /*seekable=*/true);
  std::unique_ptr<LoopController> loop;
  std::unique_ptr<EmulatorPlant> emulator_plant;   // --plant emulator: the plant is the chip's
  HdlLoop* hdl_loop = nullptr;
  FloatLoop* float_loop = nullptr;
  if (spec.implementation == "hdl") {
    HdlLoopOptions o;
    o.program = bundle.controller_program(spec.variant, request.lanes, spec.controller_dir);
    o.table_dir = bundle.interp_dir();
    o.variant = spec.variant;
    o.compensation = spec.compensation;
    o.interpolator = interp;
    o.fst_path = trace_out ? trace_out->reserve() : "";
    o.skip_idle = request.skip_idle;
    o.lanes = request.lanes;
    o.emulator = emulator;
    o.emulator_dir = bundle.dir() + "/plant_emulator_nonlinear";
    auto h = std::make_unique<HdlLoop>(o);
    hdl_loop = h.get();
    loop = std::move(h);
    if (emulator) {
      emulator_plant = std::make_unique<EmulatorPlant>(*hdl_loop, model, plant.step_clocks(), o.emulator_dir,
                                                       on_off("--noise", request.noise, true), po.seed, po.speed_rpm);
      plant.use_external(emulator_plant.get());
    }
  } else {
    result.dac_offsets = measure_hdl_dac_offsets(bundle, spec.variant, spec.compensation, interp, spec.controller_dir);
    controller::FloatController fc = float_controller(bundle, spec, interp);
    fc.set_compensation(spec.compensation);
    auto f = std::make_unique<FloatLoop>(std::move(fc), spec.variant, result.dac_offsets);
    float_loop = f.get();
    loop = std::move(f);
  }

  // Gain scheduling over speed (bench/gain_schedule.h): a speed-ramp scenario always has the
  // scheduler (its report section and CSV columns); with the schedule off it keeps the start design.
  GainScheduleSetup gs;
  if (scenario.speed_ramp) gs = make_gain_schedule(bundle, spec, request.lanes, interp, hdl_loop, float_loop);
  GainScheduler* gain = gs.scheduler.get();
  const std::vector<std::shared_ptr<const controller::FloatController>>& float_designs = gs.float_designs;

  // Faults (bench/faults.h): the controller seen through a faulty sensor or amplifier.
  std::unique_ptr<FaultyController> faulty;
  LoopController* in_loop = loop.get();
  const FaultSpec& fault = request_fault(request, scenario);
  result.fault = fault;
  if (fault.kind != FaultKind::kNone && fault.kind != FaultKind::kBladeLoss) {
    faulty = std::make_unique<FaultyController>(*loop, fault, po.seed);
    in_loop = faulty.get();
  }

  Scheduler scheduler(model, plant, *in_loop);
  const double duration = request.duration_s.value_or(scenario.duration_s);
  const uint64_t clocks = sample_clock_at_or_after(duration);
  if (scenario.speed_ramp) scheduler.schedule_speed_ramp(0.0, end_speed_rpm, duration);
  if (gain) scheduler.add(*gain);  // before the shadow and the sink: they read its decisions
  const bool has_event = scenario.reference_step_pu != 0.0 || scenario.disturbance_pu != 0.0;
  const uint64_t event_clock = has_event ? sample_clock_at_or_after(scenario.event_time_s) : 0;
  if (scenario.reference_step_pu != 0.0)
    scheduler.schedule_reference(scenario.event_time_s, scenario.reference_axis, scenario.reference_step_pu);
  if (scenario.disturbance_pu != 0.0)
    scheduler.schedule_disturbance(scenario.event_time_s, scenario.disturbance_pu * model.force_base_n, 0.0);

  MetricsOptions mo;
  mo.event_clock = event_clock;
  mo.reference_step_pu = scenario.reference_step_pu;
  mo.settling_band_pu = kSettlingBandPu;
  mo.stable_band_pu = kStableBandPu;
  mo.run_clocks = clocks;
  mo.final_window_clocks =
      std::min(sample_clock_at_or_after(kFinalWindowS), (clocks - std::min(clocks, event_clock)) / 2 / kSampleClocks * kSampleClocks);
  MetricsExtension metrics(mo);
  scheduler.add(metrics);
  std::unique_ptr<BladeLoss> blade_loss;
  if (fault.kind == FaultKind::kBladeLoss) {
    blade_loss = std::make_unique<BladeLoss>(plant, fault, model.force_base_n);
    scheduler.add(*blade_loss);
  }
  // The outcome after the fault, or after the scenario's event (the start without one).
  FaultMonitor fault_monitor(fault.kind != FaultKind::kNone ? fault.time_s : seconds_of_clock(event_clock),
                             kStableBandPu);
  scheduler.add(fault_monitor);
  OverrunWatch overrun_watch(request.on_overrun == "stop");
  scheduler.add(overrun_watch);
  std::unique_ptr<Sweep> sweep;
  if (scenario.sweep) {
    sweep = std::make_unique<Sweep>(sweep_options(request), model.current_base_a);
    // on the chip the sum is the emulator's (its excitation port, on the DAC's grid); the plant records it
    scheduler.set_excitation(emulator_plant ? emulator_plant->excite(*sweep) : sweep.get());
    scheduler.add(*sweep);
  }
  std::unique_ptr<BearingVibration> vibration;
  if (scenario.vibration_from_s >= 0.0) {
    vibration = std::make_unique<BearingVibration>(sample_clock_at_or_after(scenario.vibration_from_s));
    scheduler.add(*vibration);
  }

  std::unique_ptr<FloatShadow> shadow;
  if (spec.shadow_float) {
    controller::FloatController fc = float_controller(bundle, spec, interp);
    fc.set_compensation(spec.compensation);
    shadow = std::make_unique<FloatShadow>(std::move(fc));
    if (gain && spec.gain_schedule) {
      shadow->set_designs(float_designs);
      gain->add_follower(*shadow);
    }
    scheduler.add(*shadow);
  }
  SignalSink sink;
  if (shadow) sink.use_shadow(shadow.get());
  if (gain) sink.use_gain_schedule(gain);
  if (request.plant_model == "full") sink.use_bending_modes_beyond_4(plant);
  if (sweep) sink.use_excitation();
  if (request.csv_words) sink.use_words();
  if (!spec.csv.empty()) sink.open_csv(spec.csv);
  for (const std::string& url : spec.lcm_urls) sink.add_publisher(url, request.lcm_rate_hz);
  if (spec.keep_trajectory) sink.keep_trajectory(clocks / kSampleClocks + 2);
  scheduler.add(sink);
  InterruptCheck interrupt;
  scheduler.add(interrupt);
  RealtimePacer pacer;
  if (request.realtime) scheduler.add(pacer);
  ProgressBar progress(scenario.name + (spec.label.empty() ? "" : " (" + spec.label + ")") + " " +
                       spec.implementation);
  if (spec.progress) scheduler.add(progress);

  result.peak_rss_kb_start = peak_rss_kb();
  const auto t0 = std::chrono::steady_clock::now();
  scheduler.run(clocks);
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  sink.close();

  result.peak_rss_kb_end = peak_rss_kb();
  result.metrics = metrics.metrics();
  result.fault_outcome = fault_monitor.outcome();
  if (faulty) {
    result.fault_altered_samples = faulty->altered_samples();
    result.fault_altered_dac_writes = faulty->altered_dac_writes();
  }
  result.overrun_seen = overrun_watch.seen();
  result.overrun_first_s = overrun_watch.first_s();
  result.counters = scheduler.counters();
  result.clocks = scheduler.clock();
  result.simulated_s = scheduler.time_s();
  result.stop_reason = scheduler.stop_reason();
  result.trajectory = sink.trajectory();
  result.csv_rows = sink.rows();
  result.published_bytes = sink.published_bytes();
  result.plant_step_clocks = plant.step_clocks();
  result.plant_step_method = plant::step_method_name(plant.options().step_method);
  result.dac_hold_clocks_max = scheduler.dac_hold_clocks_max();
  if (gain) {
    GainScheduleResult& g = result.schedule;
    g.present = true;
    g.enabled = gain->enabled();
    g.hysteresis_rpm = gain->rule().hysteresis_rpm;
    g.design_speeds_rpm = gain->rule().speeds_rpm;
    g.initial = gain->initial();
    g.ramp_start_rpm = 0.0;
    g.ramp_end_rpm = end_speed_rpm;
    g.ramp_end_s = seconds_of_clock(clocks);
    g.words_per_stream = gain->words_per_stream();
    g.swaps = gain->swaps();
    g.last_tick = result.clocks / kSampleClocks * kSampleClocks;
    g.final_design = gain->design_at(g.last_tick);
    g.clearance_m = po.touchdown_clearance_m;
    if (hdl_loop) {
      g.hdl = true;
      g.hdl_bank_swap_count = hdl_loop->bank_swap_count();
      g.hdl_streamed_words = hdl_loop->streamed_words();
      g.hdl_bank_change_ticks = hdl_loop->bank_change_ticks();
      // The HDL's own banks against the plan: every planned swap took effect at its tick, no other.
      check_hdl_swaps(*gain, *hdl_loop, g.last_tick);
    }
  }
  if (sweep) {
    result.swept = true;
    result.sweep_options = sweep->options();
    result.sweep_frequencies_hz = sweep->multisine().frequencies_hz();
    result.sweep_line_amplitude_a = sweep->multisine().line_amplitude();
    result.sweep_peak_a = sweep->multisine().peak();
    result.sweep_on_emulator = emulator_plant != nullptr;
    result.responses = sweep->estimate();
  }
  if (vibration && vibration->measured()) {
    result.vibration = true;
    result.vibration_from_s = seconds_of_clock(vibration->from_clock());
    result.clearance_m = po.touchdown_clearance_m;
    for (int b = 0; b < 2; ++b) {
      result.vibration_peak_m[static_cast<size_t>(b)] = vibration->peak_m(b);
      result.vibration_peak_time_s[static_cast<size_t>(b)] = vibration->peak_time_s(b);
    }
  }
  if (shadow) {
    result.shadow = true;
    result.shadow_rms_pu = shadow->rms_difference_pu();
    result.shadow_max_pu = shadow->max_difference_pu();
    result.shadow_samples = shadow->compared();
  }
  if (trace_out) {  // the controller closes the FST file; then it replaces the target
    faulty.reset();
    hdl_loop = nullptr;
    loop.reset();
    const std::string problem = fst_problem(trace_out->reserve());
    if (!problem.empty())
      throw OutputError("--trace " + spec.trace + ": the FST file written " + problem +
                        " (free some space, or choose another file)");
    trace_out->commit();
  }
  return result;
}

HdlFloatDifference compare_trajectories(const Trajectory& hdl, const Trajectory& flt) {
  HdlFloatDifference d;
  const size_t n = std::min(hdl.clock.size(), flt.clock.size());
  double sum_sq = 0.0;
  for (size_t i = 0; i < n; ++i) {
    if (hdl.clock[i] != flt.clock[i]) throw std::logic_error("compare_trajectories: the runs' samples differ");
    const double e = hdl.sensor_pu[i][0] - flt.sensor_pu[i][0];
    sum_sq += e * e;
    d.max_pu = std::max(d.max_pu, std::fabs(e));
    d.peak_pu = std::max(d.peak_pu, std::fabs(hdl.sensor_pu[i][0]));
  }
  d.samples = n;
  d.rms_pu = n ? std::sqrt(sum_sq / static_cast<double>(n)) : 0.0;
  return d;
}

int run_bench(const BenchRequest& rq, ojson& report, std::map<std::string, uint64_t>* published_bytes) {
  const Job job = resolve_request(rq, report);
  const Scenario* sc = &job.scenario;
  const model::ModelBundle& bundle = *job.model;
  const plant::PlantModel& model = bundle.plant();
  const std::vector<RunSpec>& runs = job.runs;

  // ---- run (each result goes into the report as soon as it is there)
  bool first = true;
  for (const RunSpec& spec : runs) {
    RunResult r = run_once(bundle, *sc, rq, spec);
    if (published_bytes)
      for (const auto& [url, bytes] : r.published_bytes) (*published_bytes)[url] = bytes;
    ojson j = run_json(model, *sc, r);
    if (rq.compare_float) {
      RunSpec fs = spec;
      fs.implementation = "float";
      fs.csv = with_suffix(spec.csv, "float");
      fs.trace.clear();
      fs.lcm_urls.clear();
      fs.label = spec.label.empty() ? "float" : spec.label + ", float";
      fs.shadow_float = false;
      RunResult f = run_once(bundle, *sc, rq, fs);
      const HdlFloatDifference d = compare_trajectories(r.trajectory, f.trajectory);
      j["hdl_vs_float_rms_pu"] = d.rms_pu;
      j["hdl_vs_float_max_pu"] = d.max_pu;
      j["hdl_vs_float_rms_percent_of_peak"] = d.peak_pu > 0 ? 100.0 * d.rms_pu / d.peak_pu : 0.0;
      j["hdl_vs_float_samples"] = d.samples;
      j["float"] = run_json(model, *sc, f);
    }
    if (first)
      for (auto it = j.begin(); it != j.end(); ++it) report[it.key()] = it.value();
    first = false;
    if (!spec.label.empty()) report["runs"][spec.label] = j;
  }
  if (runs.size() > 1) {
    const double comp_peak = report["runs"]["compensated"]["sensor1_peak_error_pu"].get<double>();
    const double plain_peak = report["runs"]["uncompensated"]["sensor1_peak_error_pu"].get<double>();
    report["compensation_peak_ratio"] = plain_peak > 0 ? comp_peak / plain_peak : 0.0;
  }
  return 0;
}

}  // namespace amb::bench
