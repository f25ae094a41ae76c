#include "bench/request.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "amb_controller_model.h"
#include "bench/emulator_plant.h"
#include "bench/format.h"
#include "bench/output_file.h"

namespace amb::bench {

namespace {

using ojson = nlohmann::ordered_json;

}  // namespace

verilated::Interpolator interpolator_of(const std::string& name) {
  if (name == "sum_of_areas") return verilated::Interpolator::kSumOfAreas;
  if (name == "quadratic") return verilated::Interpolator::kQuadratic;
  throw UsageError("--interpolator " + name + ": not a method (choose sum_of_areas or quadratic)");
}

// The fault of the command line (kind kNone without --fault), defaults filled in.
FaultSpec request_fault(const BenchRequest& rq, const Scenario& scenario) {
  FaultSpec f;
  if (rq.fault.empty()) return f;
  try {
    f.kind = fault_kind_of(rq.fault);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  // Default onset: the scenario's event, or 5 ms (100 samples of steady levitation first).
  f.time_s = rq.fault_time_s.value_or(scenario.event_time_s > 0.0 ? scenario.event_time_s : 0.005);
  f.axis = rq.fault_axis.value_or(0);
  f.value = rq.fault_value.value_or(default_fault_value(f.kind));
  return f;
}

bool on_off(const std::string& option, const std::string& value, bool fallback) {
  if (value.empty()) return fallback;
  if (value == "on") return true;
  if (value == "off") return false;
  throw UsageError(option + " " + value + ": must be on or off");
}

SweepOptions sweep_options(const BenchRequest& rq) {
  SweepOptions o;
  if (rq.sweep_axes) {
    o.axes.clear();
    std::string list = *rq.sweep_axes + ",";
    for (size_t start = 0, comma; (comma = list.find(',', start)) != std::string::npos; start = comma + 1) {
      const std::string name = list.substr(start, comma - start);
      const int axis = bearing_axis_of(name);
      if (axis < 0)
        throw UsageError("--sweep-axes " + *rq.sweep_axes + ": '" + name +
                         "' is not a bearing axis (bearing_a_x, bearing_a_y, bearing_b_x, bearing_b_y or 0..3)");
      o.axes.push_back(axis);
    }
  }
  if (rq.sweep_periods) o.periods = *rq.sweep_periods;
  if (rq.sweep_period_samples) o.period_samples = *rq.sweep_period_samples;
  if (rq.sweep_amplitude_pu) o.rms_pu = *rq.sweep_amplitude_pu;
  try {
    Sweep::check(o);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return o;
}

DesignChoice choose_design(const model::ModelBundle& bundle, const std::string& variant, double speed_rpm,
                           const std::string& design_speed) {
  const std::vector<DesignChoice>& designs = bundle.designs(variant);
  std::string speeds;
  for (const DesignChoice& d : designs) speeds += (speeds.empty() ? "" : ", ") + fmt(d.speed_rpm);
  if (design_speed == "auto") {
    const DesignChoice* best = &designs.front();
    for (const DesignChoice& d : designs)  // strictly nearer only: a tie keeps the lower (listed first)
      if (std::fabs(d.speed_rpm - speed_rpm) < std::fabs(best->speed_rpm - speed_rpm)) best = &d;
    return *best;
  }
  size_t used = 0;
  double want = 0.0;
  try {
    want = std::stod(design_speed, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != design_speed.size() || design_speed.empty())
    throw UsageError("--design-speed " + design_speed + ": must be auto or a design speed in rpm (for " + variant +
                     ": " + speeds + ")");
  for (const DesignChoice& d : designs)
    if (d.speed_rpm == want) return d;
  throw UsageError("--design-speed " + design_speed + ": " + variant + " has no design at " + fmt(want) +
                   " rpm (it has " + speeds + "; config/controller.toml [schedule]), or use auto");
}

std::string with_suffix(const std::string& path, const std::string& label) {
  if (path.empty() || label.empty()) return path;
  const std::filesystem::path p(path);
  return (p.parent_path() / (p.stem().string() + "." + label + p.extension().string())).string();
}

namespace {

// The job's output files: each a file of its own (links followed), and a device or FIFO only for
// an output that the job writes once (bench/output_file.h writes the rest).
void check_outputs(const BenchRequest& rq, const std::vector<RunSpec>& runs) {
  std::vector<std::pair<std::string, std::string>> outputs;  // option, path
  if (!rq.report.empty()) outputs.emplace_back("--report", rq.report);
  if (!rq.lcm_log.empty()) outputs.emplace_back("--lcm-log", rq.lcm_log);
  for (const RunSpec& r : runs) {
    if (!r.csv.empty()) outputs.emplace_back("--csv", r.csv);
    if (!r.csv.empty() && rq.compare_float) outputs.emplace_back("--csv", with_suffix(r.csv, "float"));
    if (!r.trace.empty()) outputs.emplace_back("--trace", r.trace);
  }
  const bool several = runs.size() > 1 || rq.compare_float;
  if (several && !rq.csv.empty() && OutputFile("--csv", rq.csv).stream())
    throw UsageError("--csv " + rq.csv + ": a device or FIFO, and this job writes a CSV per run (" +
                     with_suffix(rq.csv, runs.size() > 1 ? "uncompensated" : "float") +
                     " beside it); give a file name");
  std::vector<std::string> files;
  for (const auto& [option, path] : outputs) files.push_back(OutputFile::resolved(path));
  for (size_t i = 0; i < outputs.size(); ++i)
    for (size_t k = 0; k < i; ++k)
      if (files[i] == files[k])
        throw UsageError(outputs[k].first + " " + outputs[k].second + " and " + outputs[i].first + " " +
                         outputs[i].second + " are the same file: give each output its own");
}

}  // namespace

Job resolve_request(const BenchRequest& rq, ojson& report) {
  Job job;
  const Scenario* found = find_scenario(rq.scenario);
  if (!found)
    throw UsageError("--scenario " + rq.scenario + ": no such scenario (choose one of " + scenario_names() +
                     "; hil_bench --list-scenarios)");
  job.scenario = *found;
  Scenario& scenario = job.scenario;
  const Scenario* sc = &scenario;
  if (rq.force_pu) {
    if (!(std::fabs(*rq.force_pu) <= kMaxForcePu))
      throw UsageError("--force " + fmt(*rq.force_pu) + ": the step force must be within +-" + fmt(kMaxForcePu) + " pu");
    scenario.disturbance_pu = *rq.force_pu;
  }
  if (rq.reference_pu) {
    if (!(std::fabs(*rq.reference_pu) <= kMaxReferencePu))
      throw UsageError("--reference " + fmt(*rq.reference_pu) + ": the reference step must be within +-" + fmt(kMaxReferencePu) + " pu (the air gap is 1 pu)");
    scenario.reference_step_pu = *rq.reference_pu;
  }
  if ((scenario.disturbance_pu != 0.0 || scenario.reference_step_pu != 0.0) && scenario.event_time_s == 0.0)
    scenario.event_time_s = 0.005;  // a step added to a scenario without one: after 100 samples, as the others
  const bool sweep_asked = rq.sweep_axes || rq.sweep_periods || rq.sweep_period_samples || rq.sweep_amplitude_pu;
  if (sweep_asked && !sc->sweep)
    throw UsageError("--sweep-*: options of the sweep scenario (--scenario sweep), not of " + sc->name);
  if (sc->sweep) {
    if (rq.duration_s)
      throw UsageError("--duration: the sweep's length follows from its periods (use --sweep-periods, "
                       "--sweep-period-samples or --sweep-axes)");
    scenario.duration_s = static_cast<double>(Sweep::run_samples(sweep_options(rq))) * seconds_of_clock(kSampleClocks);
    if (scenario.duration_s > kMaxDurationS)
      throw UsageError("--sweep-periods/--sweep-period-samples/--sweep-axes: the sweep would run " +
                       fmt(scenario.duration_s) + " s, more than " + fmt(kMaxDurationS) + " s (give fewer or shorter periods)");
  }
  report["scenario"] = sc->name;
  report["description"] = sc->summary;
  report["paper"] = sc->paper;

  // ---- options that need no model
  interpolator_of(rq.interpolator);
  if (!verilated::AmbControllerModel::has_build(interpolator_of(rq.interpolator), rq.lanes))
    throw UsageError("--lanes " + std::to_string(rq.lanes) + " with --interpolator " + rq.interpolator +
                     ": no such Verilated build (use --lanes 1, or --lanes 4 with sum_of_areas)");
  on_off("--touchdown", rq.touchdown, true);
  on_off("--compensation", rq.compensation, true);
  const double duration = rq.duration_s.value_or(sc->duration_s);
  if (!(duration > 0.0 && duration <= kMaxDurationS))
    throw UsageError("--duration " + fmt(duration) + ": must be in (0, " + fmt(kMaxDurationS) + "] s");
  // The run lasts whole samples from the first clock on: a duration that rounds to no clock would be
  // no run at all (and a run-up would have to reach its end speed at t = 0).
  if (sample_clock_at_or_after(duration) < kSampleClocks)
    throw UsageError("--duration " + fmt(duration) + ": rounds to no clock (the bench runs whole samples of " +
                     fmt(seconds_of_clock(kSampleClocks)) + " s); give at least that");
  const bool has_event = sc->reference_step_pu != 0.0 || sc->disturbance_pu != 0.0;
  if (has_event && sample_clock_at_or_after(duration) <= sample_clock_at_or_after(sc->event_time_s) + kSampleClocks)
    throw UsageError("--duration " + fmt(duration) + ": ends before the scenario's step at " + fmt(sc->event_time_s) +
                     " s (give more)");
  const double speed = rq.speed_rpm.value_or(sc->speed_rpm);
  if (!(std::fabs(speed) <= kMaxSpeedRpm))
    throw UsageError("--speed " + fmt(speed) + ": must be within +-" + fmt(kMaxSpeedRpm) + " rpm");
  if (!rq.schedule.empty() && !sc->speed_ramp)
    throw UsageError("--schedule " + rq.schedule + ": only for a scenario whose speed changes (runup); " + sc->name +
                     " runs at one speed (pick its design with --design-speed)");
  const bool gain_schedule = on_off("--schedule", rq.schedule, sc->gain_schedule);
  // The design at start: for the speed the rotor has then (a run-up: 0 rpm).
  const double start_speed = sc->speed_ramp ? 0.0 : speed;
  if (rq.plant_step_clocks && !(*rq.plant_step_clocks >= 1 && kSampleClocks % static_cast<uint64_t>(*rq.plant_step_clocks) == 0))
    throw UsageError("--plant-step " + std::to_string(*rq.plant_step_clocks) +
                     ": must divide the 5000-clock sample period (e.g. 100, 250, 500)");
  if (!(rq.lcm_rate_hz > 0.0 && rq.lcm_rate_hz <= kMaxLcmRateHz))
    throw UsageError("--lcm-rate " + fmt(rq.lcm_rate_hz) + ": must be in (0, " + fmt(kMaxLcmRateHz) +
                     "] Hz (at most one message a sample)");
  if (rq.on_overrun != "continue" && rq.on_overrun != "stop")
    throw UsageError("--on-overrun " + rq.on_overrun + ": must be continue or stop");
  if (rq.fault.empty() && (rq.fault_time_s || rq.fault_axis || rq.fault_value))
    throw UsageError("--fault-time/--fault-axis/--fault-value need --fault KIND (one of sensor-stuck, sensor-noise, "
                     "current-limit, amplifier-saturation, blade-loss)");
  const FaultSpec fault = request_fault(rq, *sc);
  if (fault.kind != FaultKind::kNone) {
    if (!(fault.time_s >= 0.0 && fault.time_s < duration))
      throw UsageError("--fault-time " + fmt(fault.time_s) + ": must be in [0, " + fmt(duration) + ") s (within the run)");
    if (rq.fault_axis && fault.kind != FaultKind::kSensorStuck && fault.kind != FaultKind::kSensorNoise)
      throw UsageError("--fault-axis: only for sensor-stuck and sensor-noise (the fault " + rq.fault + " has no axis)");
    if (fault.axis < 0 || fault.axis >= kAxes)
      throw UsageError("--fault-axis " + std::to_string(fault.axis) + ": must be a sensor axis 0..3 (A x, A y, B x, B y)");
    if (rq.fault_value && fault.kind == FaultKind::kSensorStuck)
      throw UsageError("--fault-value: sensor-stuck takes none (the sensor keeps the word it had at --fault-time)");
    const double v = fault.value;
    if (fault.kind == FaultKind::kSensorNoise && !(v > 0.0 && v <= 1.0))
      throw UsageError("--fault-value " + fmt(v) + ": sensor-noise rms must be in (0, 1] pu");
    if (fault.kind == FaultKind::kCurrentLimit && !(v > 0.0 && v <= 1.0))
      throw UsageError("--fault-value " + fmt(v) + ": current-limit must be in (0, 1] pu of the maximum current");
    if (fault.kind == FaultKind::kAmplifierSaturation && !(v > 0.0 && v <= 1.0))
      throw UsageError("--fault-value " + fmt(v) + ": amplifier-saturation slew must be in (0, 1] pu per sample");
    if (fault.kind == FaultKind::kBladeLoss && !(v > 0.0 && v <= 2.0))
      throw UsageError("--fault-value " + fmt(v) + ": blade-loss force must be in (0, 2] pu");
    if (fault.kind == FaultKind::kBladeLoss && speed == 0.0)
      throw UsageError("--fault blade-loss needs a turning rotor: give --speed RPM (or --scenario unbalance)");
  }

  on_off("--noise", rq.noise, true);
  if (rq.plant_model == "emulator") {
    // What the HDL emulator (docs/plant_emulator.md) does not model, or what the closed chip cannot take.
    std::string why;
    if (sc->speed_ramp)
      why = "the speed changes in the run; the emulator runs the program of one speed (--speed RPM, a speed of "
            "config/controller.toml [schedule])";
    else if (fault.kind != FaultKind::kNone)
      why = "a fault acts between the controller and the plant, which are one chip here";
    else if (!rq.touchdown.empty() && on_off("--touchdown", rq.touchdown, false))
      why = "--touchdown on: the emulator has no retainer contact (it reports a rotor at the clearance as a touchdown)";
    else if (rq.lanes != 1 || rq.interpolator != "sum_of_areas")
      why = "the closed chip (hdl/hil_top.sv) has the 1-lane controller with the sum of areas";
    else if (rq.compare_float || rq.controller.rfind("float", 0) == 0)
      why = "the controller on the chip is the HDL; a float controller cannot close the loop there";
    else if (rq.plant_step_clocks)
      why = "--plant-step: the emulator updates every 500 clocks (5 us), its own period";
    else if (!rq.plant_method.empty())
      why = "--plant-method: the emulator's update is its own (ZOH state space + force table)";
    if (!why.empty()) throw UsageError("--plant emulator --scenario " + sc->name + ": " + why);
  }

  // ---- the model
  const std::string& md = rq.model_dir;
  job.model = model::ModelBundle::load(md, rq.plant_model == "full" ? "plant_full.json" : "plant.json");
  const model::ModelBundle& bundle = *job.model;
  const plant::PlantModel& model = bundle.plant();
  if (rq.plant_model == "emulator") {
    // the emulator's program is compiled at the controller's design speeds only (gen/plant_emulator.py)
    const std::vector<double> speeds = emulator_speeds_rpm(bundle.dir() + "/plant_emulator_nonlinear");
    if (std::find(speeds.begin(), speeds.end(), speed) == speeds.end()) {
      std::string list;
      for (double v : speeds) list += (list.empty() ? "" : ", ") + fmt(v);
      throw UsageError("--plant emulator --speed " + fmt(speed) + ": the emulator's program is compiled at " + list +
                       " rpm (config/controller.toml [schedule] speeds_rpm); give one of them");
    }
  }
  const std::string controller_json = bundle.controller_file().path();
  const std::vector<std::string>& variants = bundle.variants();
  auto is_compensated = [&](const std::string& v) { return bundle.compensated(v); };
  auto known = [&](const std::string& v) { return std::find(variants.begin(), variants.end(), v) != variants.end(); };
  std::string variant_list;
  for (const auto& v : variants) variant_list += (variant_list.empty() ? "" : ", ") + v;

  // ---- the controller(s)
  std::string implementation = "hdl", chosen;
  if (rq.controller == "float") {
    implementation = "float";
  } else if (rq.controller.rfind("float:", 0) == 0) {
    implementation = "float";
    chosen = rq.controller.substr(6);
  } else {
    chosen = rq.controller;
  }
  if (!chosen.empty() && !known(chosen))
    throw UsageError("--controller " + rq.controller + ": no such controller (choose one of " + variant_list +
                     ", float or float:VARIANT)");
  if (implementation == "float" && !rq.trace.empty())
    throw UsageError("--trace needs the HDL in the loop (not --controller float); use --compare-float to trace the HDL run");
  if (implementation == "float" && rq.compare_float)
    throw UsageError("--compare-float runs the HDL and the float controller: leave out --controller float");
  if (rq.csv_words && rq.csv.empty()) throw UsageError("--csv-words adds columns to the CSV: give --csv FILE too");

  std::vector<RunSpec>& runs = job.runs;
  auto make_run = [&](const std::string& label, const std::string& variant, bool comp) {
    if (!known(variant))
      throw model::ModelError(controller_json, "variants",
                              "no controller variant " + variant + " for scenario " + sc->name + " (has " +
                                  variant_list + ")",
                              model::kRunGen);
    const bool compensated = is_compensated(variant);
    if (comp && !compensated)
      throw UsageError("--compensation on: controller " + variant +
                       " outputs currents; the compensation needs a force-reference variant (e.g. flexible_compensated)");
    if (!comp && compensated)
      throw UsageError("--compensation off: controller " + variant +
                       " outputs force references, which need the compensation; use a current-input variant (e.g. flexible_balanced)");
    RunSpec r;
    r.label = label;
    r.implementation = implementation;
    r.variant = variant;
    r.compensation = comp;
    const DesignChoice design = choose_design(bundle, variant, start_speed, rq.design_speed);
    r.controller_dir = design.dir;
    r.design_speed_rpm = design.speed_rpm;
    r.gain_schedule = sc->speed_ramp && gain_schedule;
    r.csv = with_suffix(rq.csv, label == "uncompensated" ? label : "");
    r.trace = with_suffix(rq.trace, label == "uncompensated" ? label : "");
    r.lcm_urls = rq.lcm_urls;
    r.lcm_log = rq.lcm_log;
    r.keep_trajectory = rq.compare_float;
    r.shadow_float = rq.compare_float && implementation == "hdl";
    r.progress = rq.progress;
    runs.push_back(r);
  };
  auto first_compensated = [&](bool want) {
    for (const auto& v : variants)
      if (is_compensated(v) == want && v != "rigid") return v;
    throw model::ModelError(controller_json, "variants",
                            "no " + std::string(want ? "compensated" : "current-input") + " flexible controller variant",
                            model::kRunGen);
  };

  if (!sc->uncompensated_variant.empty() && rq.compensation.empty()) {
    // The paired scenario: --controller VARIANT replaces the half of its kind.
    std::string comp_v = sc->variant, plain_v = sc->uncompensated_variant;
    if (!chosen.empty()) (is_compensated(chosen) ? comp_v : plain_v) = chosen;
    make_run("compensated", comp_v, true);
    make_run("uncompensated", plain_v, false);
  } else {
    std::string v = chosen;
    bool comp;
    if (!v.empty()) {
      comp = on_off("--compensation", rq.compensation, is_compensated(v));
    } else if (!sc->uncompensated_variant.empty()) {  // paired scenario, one half
      comp = on_off("--compensation", rq.compensation, true);
      v = comp ? sc->variant : sc->uncompensated_variant;
    } else {
      v = sc->variant;
      comp = on_off("--compensation", rq.compensation, sc->compensation);
      if (comp != is_compensated(v)) v = first_compensated(comp);
    }
    make_run("", v, comp);
  }

  check_outputs(rq, runs);

  report["seed"] = rq.seed.value_or(model.defaults.seed);
  report["duration_s"] = duration;
  report["speed_rpm"] = speed;
  report["event_time_s"] = has_event ? ojson(seconds_of_clock(sample_clock_at_or_after(sc->event_time_s))) : ojson(nullptr);
  report["reference_step_pu"] = sc->reference_step_pu;
  report["disturbance_pu"] = sc->disturbance_pu;
  report["disturbance_n"] = sc->disturbance_pu * model.force_base_n;
  report["touchdown_bearings"] = on_off("--touchdown", rq.touchdown, sc->touchdown_bearings);
  report["interpolator"] = rq.interpolator;
  report["plant_model"] = rq.plant_model;
  report["noise"] = on_off("--noise", rq.noise, true);
  report["plant_modes"] = model.n_modes;
  report["lanes"] = rq.lanes;
  report["model"] = std::filesystem::absolute(md).lexically_normal().string();
  report["position_base_um"] = model.position_base_m * 1e6;
  report["force_base_n"] = model.force_base_n;
  return job;
}

}  // namespace amb::bench
