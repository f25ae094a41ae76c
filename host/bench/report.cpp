#include "lcm/publisher.h"
#include "bench/report.h"

#include <cmath>
#include <limits>
#include <optional>

namespace amb::bench {

namespace {

using ojson = nlohmann::ordered_json;

ojson nullable(const std::optional<double>& v) { return v ? ojson(*v) : ojson(nullptr); }
ojson finite_or_null(double v) { return std::isfinite(v) ? ojson(v) : ojson(nullptr); }

}  // namespace

const std::vector<std::string>& wall_clock_keys() {
  static const std::vector<std::string> keys = {"wall_s", "real_time_factor", "clocks_per_s", "peak_rss_kb_start",
                                                 "peak_rss_kb_end"};
  return keys;
}

ojson run_json(const plant::PlantModel& model, const Scenario& scenario, const RunResult& r) {
  const Metrics& m = r.metrics;
  const LoopCounters& c = r.counters;
  const double lsb_pu = 2.0 * model.defaults.adc_range_pu / std::ldexp(1.0, model.defaults.adc_bits);
  ojson j;
  j["controller"] = r.spec.implementation == "float" ? "float" : r.spec.variant;
  j["implementation"] = r.spec.implementation;
  j["variant"] = r.spec.variant;
  j["compensation"] = r.spec.compensation;
  j["controller_design_speed_rpm"] = r.spec.design_speed_rpm;
  j["cycles"] = r.clocks;
  j["samples"] = c.samples;
  j["simulated_s"] = r.simulated_s;
  j["wall_s"] = r.wall_s;
  j["real_time_factor"] = r.wall_s > 0 ? r.simulated_s / r.wall_s : 0.0;
  j["clocks_per_s"] = r.wall_s > 0 ? static_cast<double>(r.clocks) / r.wall_s : 0.0;
  j["stable"] = m.stable;
  j["modal_decay"] = modal_decay_json(m.modal_decay);
  j["touchdown"] = m.touchdown;
  j["touchdown_time_s"] = m.touchdown ? ojson(m.touchdown_first_s) : ojson(nullptr);
  j["stopped"] = r.stop_reason.empty() ? ojson(nullptr) : ojson(r.stop_reason);
  j["sensor1_peak_pu"] = m.sensor1_peak_pu;
  j["sensor1_peak_um"] = m.sensor1_peak_pu * model.position_base_m * 1e6;
  j["sensor1_peak_time_s"] = m.sensor1_peak_time_s;
  j["sensor1_peak_error_pu"] = m.sensor1_peak_error_pu;
  j["sensor1_peak_error_um"] = m.sensor1_peak_error_pu * model.position_base_m * 1e6;
  j["sensor1_peak_per_pu_force"] =
      scenario.disturbance_pu != 0.0 ? ojson(m.sensor1_peak_error_pu / std::fabs(scenario.disturbance_pu)) : ojson(nullptr);
  if (scenario.reference_step_pu != 0.0) {
    j["overshoot_pu"] = m.overshoot_pu;
    j["overshoot_percent"] = 100.0 * m.overshoot_pu / std::fabs(scenario.reference_step_pu);
  } else {
    j["overshoot_pu"] = nullptr;
    j["overshoot_percent"] = nullptr;
  }
  j["settling_time_s"] = nullable(m.settling_time_s);
  j["settling_band_pu"] = kSettlingBandPu;
  // null when not measured (no sample instant in the final window: the run stopped before it)
  j["steady_state_error_pu"] = nullable(m.steady_state_error_pu);
  j["steady_state_error_lsb"] =
      m.steady_state_error_pu ? ojson(*m.steady_state_error_pu / lsb_pu) : ojson(nullptr);
  j["steady_state_rms_pu"] = nullable(m.steady_state_rms_pu);
  j["adc_lsb_pu"] = lsb_pu;
  j["final_window_max_error_pu"] =
      m.final_window_max_error_pu ? finite_or_null(*m.final_window_max_error_pu) : ojson(nullptr);
  j["final_window_samples"] = m.final_window_samples;
  j["stable_band_pu"] = kStableBandPu;
  j["max_current_a"] = m.max_current_a;
  j["max_current_pu"] = m.max_current_a / model.current_base_a;
  j["max_bearing_displacement_pu"] = m.max_bearing_displacement_pu;
  j["adc_to_dac_cycles"] = c.adc_to_dac_clocks_max;
  j["adc_to_dac_cycles_min"] = c.adc_to_dac_clocks_min;
  j["compute_cycles"] = c.compute_clocks_max;
  j["plant_step_clocks"] = r.plant_step_clocks;
  j["plant_step_method"] = r.plant_step_method;
  j["dac_hold_cycles_max"] = r.dac_hold_clocks_max;
  j["overruns"] = c.overruns;
  j["saturations"] = c.mac_saturations + c.interp_saturations;
  j["saturation_detail"] = {{"mac", c.mac_saturations},
                            {"interp", c.interp_saturations},
                            {"interp_clamps", c.interp_clamps},
                            {"dac_missing", c.dac_missing}};
  if (r.spec.implementation == "hdl") {
    j["latency_source"] = "counted by the HDL in this run (max over samples)";
    j["hdl_evaluations"] = c.evaluations;
  } else {
    j["latency_source"] = "HDL probe of the same variant: DAC channel j written dac_offsets_cycles[j] clocks after the tick";
    j["dac_offsets_cycles"] = r.dac_offsets;
  }
  if (r.shadow) {
    j["hdl_vs_float_current_rms_pu"] = r.shadow_rms_pu;
    j["hdl_vs_float_current_max_pu"] = r.shadow_max_pu;
    j["hdl_vs_float_current_samples"] = r.shadow_samples;
  }
  j["overrun_first_s"] = r.overrun_seen ? ojson(r.overrun_first_s) : ojson(nullptr);
  {
    const FaultOutcome& o = r.fault_outcome;
    ojson f;
    f["kind"] = fault_name(r.fault.kind);
    f["onset_s"] = o.onset_s;
    if (r.fault.kind == FaultKind::kSensorStuck || r.fault.kind == FaultKind::kSensorNoise) f["axis"] = r.fault.axis;
    f["value"] = r.fault.kind == FaultKind::kNone ? ojson(nullptr) : ojson(r.fault.value);
    f["outcome"] = o.outcome;
    f["outcome_time_s"] = finite_or_null(o.outcome_time_s);
    f["max_deviation_pu"] = finite_or_null(o.max_deviation_pu);
    f["altered_samples"] = r.fault_altered_samples;
    f["altered_dac_writes"] = r.fault_altered_dac_writes;
    j["fault"] = f;
  }
  if (r.schedule.present) {
    const GainScheduleResult& g = r.schedule;
    const double base_um = model.position_base_m * 1e6;
    const double clearance_pu = g.clearance_m / model.position_base_m;
    ojson gs;
    gs["enabled"] = g.enabled;
    gs["rule"] = "next design once the speed is more than hysteresis_rpm past the midpoint between two design speeds; "
                 "its image streamed into the shadow program bank one word a clock while the controller runs, the "
                 "swap requested with the last word, effective from the first sample tick at or after it";
    gs["hysteresis_rpm"] = g.hysteresis_rpm;
    gs["design_speeds_rpm"] = g.design_speeds_rpm;
    gs["start_design_rpm"] = g.design_speeds_rpm[g.initial];
    gs["final_design_rpm"] = g.design_speeds_rpm[g.final_design];
    gs["ramp"] = {{"start_rpm", g.ramp_start_rpm},
                  {"end_rpm", g.ramp_end_rpm},
                  {"end_time_s", g.ramp_end_s},
                  {"rpm_per_s", g.ramp_end_s > 0 ? (g.ramp_end_rpm - g.ramp_start_rpm) / g.ramp_end_s : 0.0},
                  {"set", "every sample instant (50 us), held over the plant steps"}};
    gs["words_per_swap"] = g.words_per_stream;
    ojson swaps = ojson::array();
    uint64_t effective = 0;
    for (const DesignSwap& w : g.swaps) {
      const bool took = w.effect_clock <= g.last_tick;
      effective += took ? 1 : 0;
      swaps.push_back({{"time_s", seconds_of_clock(w.decision_clock)},
                       {"speed_rpm", w.speed_rpm},
                       {"from_design_rpm", w.from_rpm},
                       {"to_design_rpm", w.to_rpm},
                       {"first_word_clock", w.first_clock},
                       {"request_clock", w.request_clock},
                       {"effect_clock", took ? ojson(w.effect_clock) : ojson(nullptr)},
                       {"effect_time_s", took ? ojson(seconds_of_clock(w.effect_clock)) : ojson(nullptr)},
                       {"words", w.words}});
    }
    gs["swaps"] = swaps;
    gs["swaps_requested"] = g.swaps.size();
    gs["swaps_effective"] = effective;
    gs["hdl_bank_swap_count"] = g.hdl ? ojson(g.hdl_bank_swap_count) : ojson(nullptr);
    gs["hdl_streamed_words"] = g.hdl ? ojson(g.hdl_streamed_words) : ojson(nullptr);
    gs["hdl_bank_change_clocks"] = g.hdl ? ojson(g.hdl_bank_change_ticks) : ojson(nullptr);
    gs["touchdown"] = m.touchdown;
    gs["touchdown_time_s"] = m.touchdown ? ojson(m.touchdown_first_s) : ojson(nullptr);
    gs["touchdown_speed_rpm"] =
        m.touchdown && g.ramp_end_s > 0
            ? ojson(g.ramp_start_rpm + (g.ramp_end_rpm - g.ramp_start_rpm) * std::min(1.0, m.touchdown_first_s / g.ramp_end_s))
            : ojson(nullptr);
    gs["peak_bearing_displacement_pu"] = m.max_bearing_displacement_pu;
    gs["peak_bearing_displacement_um"] = m.max_bearing_displacement_pu * base_um;
    gs["retainer_clearance_pu"] = clearance_pu;
    gs["retainer_clearance_um"] = g.clearance_m * 1e6;
    gs["peak_over_clearance"] = clearance_pu > 0 ? m.max_bearing_displacement_pu / clearance_pu : 0.0;
    j["gain_schedule"] = gs;
  }
  if (r.swept) {
    const SweepOptions& o = r.sweep_options;
    ojson sw;
    sw["excitation"] = "multisine";
    sw["phases"] = "Schroeder: phi_m = -pi m (m + 1) / M, equal amplitudes";
    ojson axes = ojson::array();
    for (int a : o.axes) axes.push_back(kBearingAxisNames[static_cast<size_t>(a)]);
    sw["axes"] = axes;
    sw["sample_rate_hz"] = static_cast<double>(kClockHz) / static_cast<double>(kSampleClocks);
    sw["period_samples"] = o.period_samples;
    sw["period_s"] = static_cast<double>(o.period_samples) * seconds_of_clock(kSampleClocks);
    sw["transient_periods"] = o.transient_periods;
    sw["periods"] = o.periods;
    sw["frequencies_hz"] = r.sweep_frequencies_hz;
    sw["rms_pu"] = o.rms_pu;
    sw["rms_a"] = o.rms_pu * model.current_base_a;
    sw["line_amplitude_a"] = r.sweep_line_amplitude_a;
    sw["peak_a"] = r.sweep_peak_a;
    sw["summing_point"] =
        r.sweep_on_emulator
            ? "the amplifiers' current reference in the emulator (hdl/hil_top.sv excitation_i): DAC code + excitation "
              "rounded to the DAC's LSB, saturated to the DAC's range"
            : "the amplifiers' current reference: DAC current + excitation, clipped to the amplifiers' range";
    sw["estimator"] = "H1 (Welch: rectangular window, one period per segment, no overlap) at the excited lines: "
                      "S = S_du / S_dd, L = -S_dc / S_du, coherence |S_du|^2 / (S_dd S_uu)";
    sw["zone_standard"] = "ISO 14839-3";
    sw["zone_limits"] = {{"A_B", kSensitivityZoneLimits[0]}, {"B_C", kSensitivityZoneLimits[1]},
                         {"C_D", kSensitivityZoneLimits[2]}};
    j["sweep"] = sw;
    ojson fr = ojson::object();
    for (const AxisResponse& a : r.responses) {
      ojson x;
      x["peak_db"] = 20.0 * std::log10(a.peak_magnitude);
      x["peak_hz"] = a.peak_hz;
      x["peak_magnitude"] = a.peak_magnitude;
      x["zone"] = a.zone;
      x["frequencies"] = a.frequencies_hz;
      std::vector<double> mag, phase, ol_mag, ol_phase;
      for (size_t m = 0; m < a.sensitivity.size(); ++m) {
        mag.push_back(20.0 * std::log10(std::abs(a.sensitivity[m])));
        phase.push_back(std::arg(a.sensitivity[m]) * 180.0 / 3.14159265358979323846);
        ol_mag.push_back(20.0 * std::log10(std::abs(a.open_loop[m])));
        ol_phase.push_back(std::arg(a.open_loop[m]) * 180.0 / 3.14159265358979323846);
      }
      x["magnitude_db"] = mag;
      x["phase_deg"] = phase;
      x["coherence"] = a.coherence;
      x["open_loop_magnitude_db"] = ol_mag;
      x["open_loop_phase_deg"] = ol_phase;
      x["averages"] = a.averages;
      x["first_sample"] = a.first_sample;
      x["last_sample"] = a.last_sample;
      x["clipped_samples"] = a.clipped_samples;
      x["max_current_pu"] = a.max_current_pu;
      fr[kBearingAxisNames[static_cast<size_t>(a.axis)]] = x;
    }
    j["frequency_response"] = fr;
  }
  if (r.vibration) {
    ojson v;
    v["standard"] = "ISO 14839-2";
    v["measure"] = "largest radial displacement |(x, y)| of the rotor at the bearing, every plant step from from_s on, "
                   "over the retainer bearings' radial clearance";
    v["from_s"] = r.vibration_from_s;
    v["zone_limits"] = {{"A_B", kVibrationZoneLimits[0]}, {"B_C", kVibrationZoneLimits[1]},
                        {"C_D", kVibrationZoneLimits[2]}};
    v["retainer_clearance_um"] = r.clearance_m * 1e6;
    ojson b = ojson::object();
    for (size_t k = 0; k < 2; ++k) {
      const double peak = r.vibration_peak_m[k];
      const double ratio = r.clearance_m > 0 ? peak / r.clearance_m : std::numeric_limits<double>::quiet_NaN();
      b[k == 0 ? "bearing_a" : "bearing_b"] = {{"peak_displacement_um", finite_or_null(peak * 1e6)},
                                               {"peak_time_s", r.vibration_peak_time_s[k]},
                                               {"over_clearance", finite_or_null(ratio)},
                                               {"zone", std::isfinite(ratio) ? ojson(vibration_zone(ratio)) : ojson(nullptr)}};
    }
    v["bearings"] = b;
    j["vibration_zones"] = v;
  }
  j["peak_rss_kb_start"] = r.peak_rss_kb_start;
  j["peak_rss_kb_end"] = r.peak_rss_kb_end;
  j["outputs"] = {{"csv", r.spec.csv.empty() ? ojson(nullptr) : ojson(r.spec.csv)},
                  {"csv_rows", r.csv_rows},
                  {"trace", r.spec.trace.empty() ? ojson(nullptr) : ojson(r.spec.trace)},
                  {"lcm", r.spec.lcm_urls}};
  if (!r.spec.lcm_log.empty() && !r.spec.lcm_urls.empty())  // the log's URL as given, not its temporary file's
    j["outputs"]["lcm"].back() = lcm::Publisher::log_url(r.spec.lcm_log);
  return j;
}

}  // namespace amb::bench
