// hil_bench: the HIL bench's command line (docs/hil_bench.md).
//
//   hil_bench --scenario disturbance [--controller VARIANT|float|float:VARIANT] [--compensation on|off]
//             [--duration S] [--speed RPM] [--seed N] [--report FILE.json] [--csv FILE]
//             [--trace FILE.fst] [--lcm [URL]] [--lcm-log FILE] [--realtime] [--model DIR] ...
//
// Exit codes: 0 the job ran (whatever its figures), 2 bad input (option, model file, LCM URL,
// output file), 1 the run failed, 130 interrupted. Every error is one line on stderr; a report
// that was started (--report) is always completed, with "status" and "error" saying why.
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench/extensions.h"
#include "bench/run.h"
#include "bench/scenario.h"
#include "lcm/publisher.h"
#include "model/model_error.h"

#ifndef AMB_DEFAULT_MODEL_DIR
#define AMB_DEFAULT_MODEL_DIR "build/model"
#endif

namespace {

using ojson = nlohmann::ordered_json;

// Writes the report atomically (a temporary file renamed over it): never half-written.
bool write_report(const std::string& path, const ojson& report, std::string* problem) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) {
      *problem = path + ": cannot write the report (check that the folder exists and is writable)";
      return false;
    }
    out << report.dump(2) << '\n';
    out.flush();
    if (!out) {
      *problem = path + ": writing the report failed (disk full?)";
      return false;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    *problem = path + ": cannot replace the report (" + ec.message() + ")";
    return false;
  }
  return true;
}

// The value of --report FILE / --report=FILE in argv ("" if none), for a command line CLI11 refused.
std::string report_argument(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--report" && i + 1 < argc) return argv[i + 1];
    if (a.rfind("--report=", 0) == 0) return a.substr(9);
  }
  return "";
}

void list_scenarios() {
  for (const amb::bench::Scenario& s : amb::bench::scenarios()) {
    std::printf("%-13s %s\n", s.name.c_str(), s.summary.c_str());
    std::printf("%-13s   controller %s%s, %g s", "", s.variant.c_str(), s.compensation ? " (compensation on)" : "",
                s.duration_s);
    if (s.reference_step_pu != 0.0) std::printf(", reference step %g pu at %g s", s.reference_step_pu, s.event_time_s);
    if (s.disturbance_pu != 0.0) std::printf(", step force %g pu at %g s", s.disturbance_pu, s.event_time_s);
    if (s.speed_ramp)
      std::printf(", run-up 0 -> %g rpm over the run, gain schedule %s", s.speed_rpm, s.gain_schedule ? "on" : "off");
    else if (s.speed_rpm != 0.0)
      std::printf(", %g rpm", s.speed_rpm);
    if (!s.uncompensated_variant.empty()) std::printf(", and %s without compensation", s.uncompensated_variant.c_str());
    if (!s.touchdown_bearings) std::printf(", no retainer bearings");
    std::printf("\n");
  }
}

std::string yes_no(const ojson& j, const char* key) {
  return j.contains(key) && j[key].is_boolean() ? (j[key].get<bool>() ? "yes" : "no") : "?";
}

std::string number(const ojson& j, const char* key, const char* format) {
  if (!j.contains(key) || !j[key].is_number()) return "-";
  char b[64];
  std::snprintf(b, sizeof b, format, j[key].get<double>());
  return b;
}

void print_run(const std::string& title, const ojson& r) {
  std::printf("%s: %s (%s%s), %s s simulated, %s clocks, %s s wall (%s x real time)\n", title.c_str(),
              r.value("variant", "?").c_str(), r.value("implementation", "?").c_str(),
              r.value("compensation", false) ? ", compensation on" : "", number(r, "simulated_s", "%.4g").c_str(),
              number(r, "cycles", "%.0f").c_str(), number(r, "wall_s", "%.3g").c_str(),
              number(r, "real_time_factor", "%.3g").c_str());
  std::printf("  stable %s, touchdown %s; sensor one peak %s pu (%s um), peak error %s pu, settling %s s, "
              "steady-state error %s pu (%s ADC LSB)\n",
              yes_no(r, "stable").c_str(), yes_no(r, "touchdown").c_str(), number(r, "sensor1_peak_pu", "%.4g").c_str(),
              number(r, "sensor1_peak_um", "%.4g").c_str(), number(r, "sensor1_peak_error_pu", "%.4g").c_str(),
              number(r, "settling_time_s", "%.4g").c_str(), number(r, "steady_state_error_pu", "%.3g").c_str(),
              number(r, "steady_state_error_lsb", "%.3g").c_str());
  if (r.contains("overshoot_percent") && r["overshoot_percent"].is_number())
    std::printf("  overshoot %s pu (%s %%)\n", number(r, "overshoot_pu", "%.4g").c_str(),
                number(r, "overshoot_percent", "%.3g").c_str());
  std::printf("  max current %s A; ADC-to-DAC %s clocks, compute %s clocks, overruns %s, saturations %s\n",
              number(r, "max_current_a", "%.4g").c_str(), number(r, "adc_to_dac_cycles", "%.0f").c_str(),
              number(r, "compute_cycles", "%.0f").c_str(), number(r, "overruns", "%.0f").c_str(),
              number(r, "saturations", "%.0f").c_str());
  if (r.contains("frequency_response") && r["frequency_response"].is_object())
    for (auto it = r["frequency_response"].begin(); it != r["frequency_response"].end(); ++it)
      std::printf("  %s: peak |S| %s dB at %s Hz, ISO 14839-3 zone %s\n", it.key().c_str(),
                  number(it.value(), "peak_db", "%.2f").c_str(), number(it.value(), "peak_hz", "%.1f").c_str(),
                  it.value().value("zone", "?").c_str());
  if (r.contains("vibration_zones") && r["vibration_zones"].contains("bearings"))
    for (auto it = r["vibration_zones"]["bearings"].begin(); it != r["vibration_zones"]["bearings"].end(); ++it)
      std::printf("  %s: peak displacement %s um = %s of the retainer clearance, ISO 14839-2 zone %s\n",
                  it.key().c_str(), number(it.value(), "peak_displacement_um", "%.4g").c_str(),
                  number(it.value(), "over_clearance", "%.3f").c_str(),
                  it.value().contains("zone") && it.value()["zone"].is_string()
                      ? it.value()["zone"].get<std::string>().c_str() : "-");
  if (r.contains("hdl_vs_float_rms_pu"))
    std::printf("  HDL vs float in the loop: sensor one rms %s pu, max %s pu (%s %% of the peak)\n",
                number(r, "hdl_vs_float_rms_pu", "%.3g").c_str(), number(r, "hdl_vs_float_max_pu", "%.3g").c_str(),
                number(r, "hdl_vs_float_rms_percent_of_peak", "%.3g").c_str());
}

void print_summary(const ojson& report) {
  if (report.contains("runs")) {
    for (auto it = report["runs"].begin(); it != report["runs"].end(); ++it)
      print_run(report.value("scenario", "?") + ", " + it.key(), it.value());
    std::printf("  compensated / uncompensated peak error: %s\n", number(report, "compensation_peak_ratio", "%.3g").c_str());
  } else {
    print_run(report.value("scenario", "?"), report);
  }
}

extern "C" void on_sigint(int) { amb::bench::request_interrupt(); }

}  // namespace

int main(int argc, char** argv) {
  amb::bench::BenchRequest rq;
  rq.model_dir = AMB_DEFAULT_MODEL_DIR;
  rq.scenario = "disturbance";
  std::string report_path, lcm_url, lcm_log;
  double duration = 0, speed = 0;
  uint64_t seed = 0;
  bool list = false;

  CLI::App app{"hil_bench: the AMB flexible-rotor HIL bench (Verilated controller HDL + C++ plant, lock-step at 100 MHz)"};
  app.add_option("--scenario", rq.scenario, "scenario to run (--list-scenarios)")->capture_default_str();
  app.add_flag("--list-scenarios", list, "list the scenarios and exit");
  app.add_option("--controller", rq.controller,
                 "controller variant of controller.json, or float / float:VARIANT (the C++ float reference in the loop)");
  app.add_option("--design-speed", rq.design_speed,
                 "controller design of the speed schedule: auto (the design speed nearest the rotor speed, "
                 "the lower on a tie) or RPM (a design speed of config/controller.toml [schedule])")
      ->capture_default_str();
  app.add_option("--schedule", rq.schedule,
                 "gain scheduling over speed in a run-up: on (stream the next design into the shadow program bank "
                 "and swap as the speed passes a midpoint) or off (keep the start design); default: the scenario's")
      ->check(CLI::IsMember({"on", "off"}));
  app.add_option("--compensation", rq.compensation, "inverse nonlinearity compensation on|off")
      ->check(CLI::IsMember({"on", "off"}));
  auto* duration_opt = app.add_option("--duration", duration, "simulated time, s (0, 60]");
  auto* speed_opt = app.add_option("--speed", speed, "rotor speed, rpm");
  double force = 0, reference = 0;
  auto* force_opt = app.add_option("--force", force, "step force through bearing A, x, pu (overrides the scenario's)");
  auto* reference_opt = app.add_option("--reference", reference, "reference step at sensor one, x, pu (overrides the scenario's)");
  int plant_step = 0;
  auto* plant_step_opt = app.add_option("--plant-step", plant_step,
                                        "plant integration step in clocks (default: config/bench_plant.toml, 500)");
  app.add_option("--plant-method", rq.plant_method,
                 "plant step: rk4 or transition (exact linear part, force-field residual held; default: config/bench_plant.toml)")
      ->check(CLI::IsMember({"rk4", "transition"}));
  auto* seed_opt = app.add_option("--seed", seed, "noise seed (default: config/bench_plant.toml)");
  app.add_option("--report", report_path, "write the report JSON here");
  app.add_option("--csv", rq.csv, "write one row per sample here");
  app.add_option("--trace", rq.trace, "FST trace of the controller HDL (slow: ~18x)");
  auto* lcm_opt = app.add_option("--lcm", lcm_url, "publish on LCM (default URL: $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0)")
                      ->expected(0, 1);
  app.add_option("--lcm-log", lcm_log, "write the LCM messages to this log file (file://FILE?mode=w)");
  app.add_option("--lcm-rate", rq.lcm_rate_hz, "LCM signal rate, Hz of simulated time")->capture_default_str();
  app.add_flag("--realtime", rq.realtime, "pace the simulation to wall-clock time");
  app.add_option("--model", rq.model_dir, "model folder (gen build output)")->capture_default_str();
  app.add_option("--touchdown", rq.touchdown, "retainer bearings on|off (default: the scenario's)")
      ->check(CLI::IsMember({"on", "off"}));
  app.add_option("--interpolator", rq.interpolator, "inverse-nonlinearity interpolator: sum_of_areas|quadratic")
      ->check(CLI::IsMember({"sum_of_areas", "quadratic"}))
      ->capture_default_str();
  app.add_option("--plant", rq.plant_model,
                 "plant model: reduced (plant.json, 4 rigid + 12 flexible modes, the paper's test plant) "
                 "or full (plant_full.json, every bending mode below 10 kHz: spillover)")
      ->check(CLI::IsMember({"reduced", "full"}))
      ->capture_default_str();
  app.add_flag("--compare-float", rq.compare_float, "also run the float reference in the loop and report the difference");
  app.add_flag("--csv-words", rq.csv_words,
               "add the ADC words the controller latched and the DAC words the plant holds to the CSV (needs --csv)");
  // On by default: bench_speed.equivalence proves it gives the same bits for every scenario. A
  // trace (--trace) wants every clock, so it turns skipping off unless --skip-idle is given.
  rq.skip_idle = true;
  auto* skip_opt = app.add_flag("--skip-idle,!--no-skip-idle", rq.skip_idle,
                                "skip evaluating the controller's idle clocks: the same bits, ~3x faster (default; "
                                "--no-skip-idle evaluates every clock; --trace alone turns it off)");
  app.add_option("--lanes", rq.lanes, "MAC lanes of the HDL controller: 1, or 4 (sum of areas; shorter busy part, faster)")
      ->check(CLI::IsMember({1, 4}))
      ->capture_default_str();

  // Faults and overruns (bench/faults.h; docs/guarantees.md).
  app.add_option("--fault", rq.fault, "inject a fault: sensor-stuck|sensor-noise|current-limit|amplifier-saturation|blade-loss")
      ->check(CLI::IsMember(amb::bench::fault_names()));
  double fault_time = 0, fault_value = 0;
  int fault_axis = 0;
  auto* fault_time_opt = app.add_option("--fault-time", fault_time, "fault onset, s of simulated time (default: the scenario's event, or 0.005)");
  auto* fault_axis_opt = app.add_option("--fault-axis", fault_axis, "sensor axis of a sensor fault, 0..3 (A x, A y, B x, B y)");
  auto* fault_value_opt = app.add_option("--fault-value", fault_value, "size of the fault, pu (bench/faults.h; defaults per kind)");
  std::string sweep_axes;
  int sweep_periods = 0, sweep_period_samples = 0;
  double sweep_amplitude = 0;
  auto* sweep_axes_opt = app.add_option("--sweep-axes", sweep_axes,
                                        "sweep: bearing axes to excite, in order (comma list of bearing_a_x, "
                                        "bearing_a_y, bearing_b_x, bearing_b_y or 0..3; default all)");
  auto* sweep_periods_opt = app.add_option("--sweep-periods", sweep_periods,
                                           "sweep: periods averaged per axis, 2..64 (default 8)");
  auto* sweep_samples_opt = app.add_option("--sweep-period-samples", sweep_period_samples,
                                           "sweep: samples per multisine period, 256..65536 (default 4096: 4.88 Hz lines)");
  auto* sweep_amplitude_opt = app.add_option("--sweep-amplitude", sweep_amplitude,
                                             "sweep: excitation rms, pu of the maximum control current (default 0.05)");
  app.add_option("--on-overrun", rq.on_overrun, "on a controller overrun: continue (count it) or stop the run")
      ->check(CLI::IsMember({"continue", "stop"}))
      ->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::ParseError& e) {
    std::string message = std::string(e.what()) + " (see hil_bench --help)";
    for (char& c : message)
      if (c == '\n') c = ' ';
    std::fprintf(stderr, "hil_bench: error: %s\n", message.c_str());
    // A --report on the command line is still completed, saying why nothing ran.
    const std::string path = report_argument(argc, argv);
    if (!path.empty()) {
      std::string problem;
      if (!write_report(path, ojson{{"status", "error"}, {"error", message}}, &problem))
        std::fprintf(stderr, "hil_bench: error: %s\n", problem.c_str());
    }
    return 2;
  }
  if (!rq.trace.empty() && skip_opt->count() == 0) rq.skip_idle = false;
  if (list) {
    list_scenarios();
    return 0;
  }
  if (duration_opt->count()) rq.duration_s = duration;
  if (speed_opt->count()) rq.speed_rpm = speed;
  if (seed_opt->count()) rq.seed = seed;
  if (force_opt->count()) rq.force_pu = force;
  if (plant_step_opt->count()) rq.plant_step_clocks = plant_step;
  if (reference_opt->count()) rq.reference_pu = reference;
  if (fault_time_opt->count()) rq.fault_time_s = fault_time;
  if (fault_axis_opt->count()) rq.fault_axis = fault_axis;
  if (fault_value_opt->count()) rq.fault_value = fault_value;
  if (sweep_axes_opt->count()) rq.sweep_axes = sweep_axes;
  if (sweep_periods_opt->count()) rq.sweep_periods = sweep_periods;
  if (sweep_samples_opt->count()) rq.sweep_period_samples = sweep_period_samples;
  if (sweep_amplitude_opt->count()) rq.sweep_amplitude_pu = sweep_amplitude;
  rq.progress = isatty(STDERR_FILENO) != 0;

  ojson report;
  report["status"] = "running";
  report["error"] = nullptr;
  std::string problem;
  if (!report_path.empty() && !write_report(report_path, report, &problem)) {
    std::fprintf(stderr, "hil_bench: error: %s\n", problem.c_str());
    return 2;
  }

  int code = 0;
  std::string error;
  std::signal(SIGINT, on_sigint);
  try {
    if (lcm_opt->count()) rq.lcm_urls.push_back(lcm_url.empty() ? amb::lcm::Publisher::default_url() : lcm_url);
    if (!lcm_log.empty()) rq.lcm_urls.push_back(amb::lcm::Publisher::log_url(lcm_log));
    code = amb::bench::run_bench(rq, report);
    if (amb::bench::interrupt_requested()) {
      code = 130;
      error = "interrupted (SIGINT): the run stopped early";
    }
  } catch (const amb::bench::UsageError& e) {
    code = 2;
    error = e.what();
  } catch (const amb::model::ModelError& e) {  // a model file: missing, malformed, inconsistent
    code = 2;
    error = e.what();
  } catch (const amb::lcm::LcmError& e) {
    code = 2;
    error = e.what();
  } catch (const amb::bench::OutputError& e) {
    code = 2;
    error = e.what();
  } catch (const std::exception& e) {
    code = 1;
    error = e.what();
  }
  // Messages of the parts are one line already; make sure of it.
  for (char& c : error)
    if (c == '\n') c = ' ';

  report["status"] = error.empty() ? "ok" : "error";
  report["error"] = error.empty() ? ojson(nullptr) : ojson(error);
  // A partial report of an interrupted run says so in its own key (status stays "error", as
  // readers of the report expect; "interrupted" tells it apart from a failure).
  report["interrupted"] = code == 130;
  if (!error.empty()) std::fprintf(stderr, "hil_bench: error: %s\n", error.c_str());
  if (error.empty() || report.contains("stable")) print_summary(report);
  if (!report_path.empty()) {
    if (!write_report(report_path, report, &problem)) {
      std::fprintf(stderr, "hil_bench: error: %s\n", problem.c_str());
      return code ? code : 2;
    }
  }
  return code;
}
