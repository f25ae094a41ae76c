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

#include <cerrno>
#include <csignal>
#include <cstring>
#include <limits>
#include <map>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench/cli_options.h"
#include "bench/extensions.h"
#include "bench/output_file.h"
#include "bench/run.h"
#include "bench/scenario.h"
#include "lcm/publisher.h"
#include "model/model_error.h"

#ifndef AMB_DEFAULT_MODEL_DIR
#define AMB_DEFAULT_MODEL_DIR "build/model"
#endif

namespace {

using ojson = nlohmann::ordered_json;

// Writes the report whole or not at all (bench/output_file.h: a temporary file renamed over it;
// a link followed; a device or FIFO written through).
bool write_report(const std::string& path, const ojson& report, std::string* problem) {
  try {
    amb::bench::OutputFile::write_whole("--report", path, report.dump(2) + "\n");
  } catch (const amb::bench::OutputError& e) {
    *problem = e.what();
    return false;
  }
  return true;
}

// Whether --report names a device or FIFO (written once, at the end: no "running" report first).
bool report_is_stream(const std::string& path) {
  try {
    return amb::bench::OutputFile("--report", path).stream();
  } catch (const amb::bench::OutputError&) {
    return false;  // write_report says what is wrong
  }
}

// The value of --report FILE / --report=FILE in argv ("" if none, or if it is given more than
// once), for a command line CLI11 refused.
std::string report_argument(int argc, char** argv) {
  std::string path;
  int given = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--report" && i + 1 < argc) {
      path = argv[++i];
      ++given;
    } else if (a.rfind("--report=", 0) == 0) {
      path = a.substr(9);
      ++given;
    }
  }
  return given == 1 ? path : "";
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
  std::string report_path, lcm_url;
  double duration = 0, speed = 0;
  uint64_t seed = 0;
  bool list = false;

  const std::string about =
      "hil_bench: the AMB flexible-rotor HIL bench (Verilated controller HDL + C++ plant, lock-step at 100 MHz)";
  CLI::App app{about};
  namespace cli = amb::bench::cli;
  cli::Declarations decl(app);
  const ojson sweep_only = {{"scenarios", {"sweep"}}};
  const ojson needs_fault = {{"requires", "--fault"}};
  const ojson run_time = {{"cost", "the run time grows with it"}};
  bool help_json = false;
  app.add_flag("--help-json", help_json, "print every option's declaration (type, range or choices, meaning) as JSON and exit");
  decl.text("--scenario", rq.scenario, "choice", "scenario to run (--list-scenarios)", amb::bench::scenario_list())
      ->capture_default_str();
  decl.set_default("--scenario", rq.scenario);
  decl.flag("--list-scenarios", list, "list the scenarios and exit");
  decl.text("--controller", rq.controller, "string",
            "controller variant of controller.json, or float / float:VARIANT (the C++ float reference in the loop)",
            {}, {{"examples", {"flexible_balanced", "flexible_compensated", "rigid", "float", "float:flexible_balanced"}}});
  decl.text("--design-speed", rq.design_speed, "string",
            "controller design of the speed schedule: auto (the design speed nearest the rotor speed, "
            "the lower on a tie) or RPM (a design speed of config/controller.toml [schedule])",
            {}, {{"examples", {"auto", "0"}}})
      ->capture_default_str();
  decl.set_default("--design-speed", rq.design_speed);
  decl.text("--schedule", rq.schedule, "choice",
            "gain scheduling over speed in a run-up: on (stream the next design into the shadow program bank "
            "and swap as the speed passes a midpoint) or off (keep the start design); default: the scenario's",
            {"on", "off"}, {{"scenarios", {"runup"}}});
  decl.text("--compensation", rq.compensation, "choice", "inverse nonlinearity compensation on|off", {"on", "off"});
  auto* duration_opt = decl.number("--duration", duration, 0.0, amb::bench::kMaxDurationS, true, false, "s",
                                   "simulated time", run_time);
  auto* speed_opt = decl.number("--speed", speed, -amb::bench::kMaxSpeedRpm, amb::bench::kMaxSpeedRpm, false, false,
                                "rpm", "rotor speed");
  double force = 0, reference = 0;
  auto* force_opt = decl.number("--force", force, -amb::bench::kMaxForcePu, amb::bench::kMaxForcePu, false, false, "pu",
                                "step force through bearing A, x (overrides the scenario's)");
  auto* reference_opt = decl.number("--reference", reference, -amb::bench::kMaxReferencePu, amb::bench::kMaxReferencePu,
                                    false, false, "pu", "reference step at sensor one, x (overrides the scenario's)");
  int plant_step = 0;
  auto* plant_step_opt = decl.integer("--plant-step", plant_step, 1, amb::bench::kSampleClocks,
                                      "plant integration step in clocks, a divisor of the 5000-clock sample "
                                      "(default: config/bench_plant.toml, 500)");
  decl.text("--plant-method", rq.plant_method, "choice",
            "plant step: rk4 or transition (exact linear part, force-field residual held; default: config/bench_plant.toml)",
            {"rk4", "transition"});
  auto* seed_opt = decl.integer("--seed", seed, 0, std::numeric_limits<uint64_t>::max(),
                                "noise seed (default: config/bench_plant.toml)");
  decl.text("--report", report_path, "path_out", "write the report JSON here");
  decl.text("--csv", rq.csv, "path_out", "write one row per sample here");
  decl.text("--trace", rq.trace, "path_out", "FST trace of the controller HDL (slow: ~18x; a regular file)",
            {}, {{"cost", "about 18 times slower"}, {"seekable", true}});
  auto* lcm_opt = app.add_option("--lcm", lcm_url, "publish on LCM (default URL: $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0)")
                      ->expected(0, 1)
                      ->type_name("[URL]");
  decl.note({{"name", "--lcm"}, {"type", "url"}, {"help", lcm_opt->get_description()}, {"value_optional", true},
             {"network", true}});
  decl.text("--lcm-log", rq.lcm_log, "path_out", "write the LCM messages to this log file (file://FILE?mode=w)");
  decl.number("--lcm-rate", rq.lcm_rate_hz, 0.0, amb::bench::kMaxLcmRateHz, true, false, "Hz",
              "LCM signal rate, of simulated time")
      ->capture_default_str();
  decl.set_default("--lcm-rate", rq.lcm_rate_hz);
  decl.flag("--realtime", rq.realtime, "pace the simulation to wall-clock time", {{"cost", "runs in wall-clock time"}});
  decl.text("--model", rq.model_dir, "path_in", "model folder (gen build output)")->capture_default_str();
  decl.text("--touchdown", rq.touchdown, "choice", "retainer bearings on|off (default: the scenario's)", {"on", "off"});
  decl.text("--interpolator", rq.interpolator, "choice", "inverse-nonlinearity interpolator",
            {"sum_of_areas", "quadratic"})
      ->capture_default_str();
  decl.set_default("--interpolator", rq.interpolator);
  decl.text("--plant", rq.plant_model, "choice",
            "plant model: reduced (plant.json, 4 rigid + 12 flexible modes, the paper's test plant) "
            "or full (plant_full.json, every bending mode below 10 kHz: spillover) "
            "or emulator (the HDL plant emulator on one chip with the controller, hdl/hil_top.sv)",
            {"reduced", "full", "emulator"})
      ->capture_default_str();
  decl.set_default("--plant", rq.plant_model);
  decl.text("--noise", rq.noise, "choice", "process and measurement noise of the plant on|off (default on)",
            {"on", "off"});
  decl.flag("--compare-float", rq.compare_float, "also run the float reference in the loop and report the difference");
  decl.flag("--csv-words", rq.csv_words,
            "add the ADC words the controller latched and the DAC words the plant holds to the CSV (needs --csv)");
  // On by default: bench_speed.equivalence proves it gives the same bits for every scenario. A
  // trace (--trace) wants every clock, so it turns skipping off unless --skip-idle is given.
  rq.skip_idle = true;
  auto* skip_opt = decl.flag("--skip-idle,!--no-skip-idle", rq.skip_idle,
                             "skip evaluating the controller's idle clocks: the same bits, ~3x faster (default; "
                             "--no-skip-idle evaluates every clock; --trace alone turns it off)");
  decl.integer("--lanes", rq.lanes, 1, 4, "MAC lanes of the HDL controller: 1, or 4 (sum of areas; shorter busy part, faster)",
               ojson::object(), {1, 4})
      ->capture_default_str();
  decl.set_default("--lanes", rq.lanes);

  // Faults and overruns (bench/faults.h; docs/guarantees.md).
  std::vector<std::string> faults = amb::bench::fault_names();
  decl.text("--fault", rq.fault, "choice", "inject a fault", faults);
  double fault_time = 0, fault_value = 0;
  int fault_axis = 0;
  auto* fault_time_opt = decl.number("--fault-time", fault_time, 0.0, amb::bench::kMaxDurationS, false, true, "s",
                                     "fault onset, of simulated time, before the run's end (default: the scenario's "
                                     "event, or 0.005)", needs_fault);
  auto* fault_axis_opt = decl.integer("--fault-axis", fault_axis, 0, 3,
                                      "sensor axis of a sensor fault (A x, A y, B x, B y)", needs_fault);
  auto* fault_value_opt = decl.number("--fault-value", fault_value, 0.0, 2.0, true, false, "pu",
                                      "size of the fault (bench/faults.h; defaults per kind; at most 1 but for "
                                      "blade-loss)", needs_fault);
  std::string sweep_axes;
  int sweep_periods = 0, sweep_period_samples = 0;
  double sweep_amplitude = 0;
  ojson sweep_cost = sweep_only;
  sweep_cost["cost"] = "the run time grows with it";
  ojson sweep_axes_decl = sweep_cost;
  sweep_axes_decl["examples"] = {"bearing_a_x", "0,1", "bearing_b_y,bearing_a_x"};
  auto* sweep_axes_opt = decl.text("--sweep-axes", sweep_axes, "string",
                                   "sweep: bearing axes to excite, in order (comma list of bearing_a_x, "
                                   "bearing_a_y, bearing_b_x, bearing_b_y or 0..3; default all)", {}, sweep_axes_decl);
  auto* sweep_periods_opt = decl.integer("--sweep-periods", sweep_periods, amb::bench::kMinPeriods,
                                         amb::bench::kMaxPeriods, "sweep: periods averaged per axis (default 8)",
                                         sweep_cost);
  auto* sweep_samples_opt = decl.integer("--sweep-period-samples", sweep_period_samples, amb::bench::kMinPeriodSamples,
                                         amb::bench::kMaxPeriodSamples,
                                         "sweep: samples per multisine period (default 4096: 4.88 Hz lines)", sweep_cost);
  auto* sweep_amplitude_opt = decl.number("--sweep-amplitude", sweep_amplitude, 0.0, amb::bench::kMaxSweepRmsPu, true,
                                          false, "pu", "sweep: excitation rms, of the maximum control current (default 0.05)",
                                          sweep_only);
  decl.text("--on-overrun", rq.on_overrun, "choice", "on a controller overrun: continue (count it) or stop the run",
            {"continue", "stop"})
      ->capture_default_str();
  decl.set_default("--on-overrun", rq.on_overrun);

  try {
    // --lcm takes its URL optionally, and CLI11 takes an empty one for none (the default URL):
    // an empty URL given is refused here, as every other empty value is.
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "--lcm=" || (a == "--lcm" && i + 1 < argc && argv[i + 1][0] == '\0')) {
        cli::refused() = "--lcm '': the URL is empty (give a URL, or --lcm alone for the default)";
        throw CLI::ValidationError("--lcm", cli::refused());
      }
    }
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::ParseError& e) {
    const bool ours = dynamic_cast<const CLI::ValidationError*>(&e) && !cli::refused().empty();
    std::string message = ours ? cli::refused() : cli::printable_lines(e.what());
    const std::string twice = "At Most 1 required but received";  // CLI11's words for an option given twice
    if (const size_t at = message.find(twice); at != std::string::npos)
      message = message.substr(0, at) + "given" + message.substr(at + twice.size()) + " times (give it once)";
    message += " (see hil_bench --help)";
    // A --report on the command line is still completed, saying why nothing ran (its own
    // problem, if it cannot be, on the same line).
    const std::string path = report_argument(argc, argv);
    std::string problem;
    if (!path.empty() && !write_report(path, ojson{{"status", "error"}, {"error", message}}, &problem))
      message += "; and " + problem;
    std::fprintf(stderr, "hil_bench: error: %s\n", message.c_str());
    return 2;
  }
  // What lists and exits writes no output: refuse one asked for, rather than exit 0 without it.
  if (list || help_json)
    for (const char* o : {"--report", "--csv", "--trace", "--lcm-log"})
      if (app.get_option(o)->count()) {
        std::fprintf(stderr, "hil_bench: error: %s: %s prints and exits, it writes no %s (leave one of them out)\n", o,
                     list ? "--list-scenarios" : "--help-json", o);
        return 2;
      }
  if (help_json) {
    std::cout << decl.dump("hil_bench", about).dump(1) << '\n';
    return std::cout.flush() ? 0 : 1;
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
  rq.report = report_path;
  if (!report_path.empty() && !report_is_stream(report_path) && !write_report(report_path, report, &problem)) {
    std::fprintf(stderr, "hil_bench: error: %s\n", problem.c_str());
    return 2;
  }

  int code = 0;
  std::string error;
  std::signal(SIGINT, on_sigint);
  // --lcm-log: the LCM library writes the log by name, into a temporary file beside it (or through
  // a device or FIFO), put in place when the run has ended.
  std::unique_ptr<amb::bench::OutputFile> lcm_log_out;
  try {
    if (lcm_opt->count()) rq.lcm_urls.push_back(lcm_url.empty() ? amb::lcm::Publisher::default_url() : lcm_url);
    if (!rq.lcm_log.empty()) {
      amb::lcm::Publisher::log_url(rq.lcm_log);  // its own checks of the name ('?')
      lcm_log_out = std::make_unique<amb::bench::OutputFile>("--lcm-log", rq.lcm_log);
      rq.lcm_urls.push_back(amb::lcm::Publisher::log_url(lcm_log_out->reserve()));
    }
    std::map<std::string, uint64_t> published;
    code = amb::bench::run_bench(rq, report, &published);
    if (lcm_log_out) {
      // The LCM library does not report a write that fails when it closes the log: its size tells.
      const std::string url = amb::lcm::Publisher::log_url(lcm_log_out->reserve());
      const uint64_t want = published.count(url) ? published[url] : 0, got = lcm_log_out->reserved_size();
      if (got != want)
        throw amb::bench::OutputError("--lcm-log " + rq.lcm_log + ": writing failed (" + std::to_string(got) + " of " +
                                      std::to_string(want) + " bytes written; free some space, or choose another file)");
      lcm_log_out->commit();
    }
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
  if (error.empty() || report.contains("stable")) print_summary(report);
  if (!report_path.empty() && !write_report(report_path, report, &problem)) {
    error += (error.empty() ? "" : "; and ") + problem;
    if (!code) code = 2;
  }
  if (!error.empty()) std::fprintf(stderr, "hil_bench: error: %s\n", error.c_str());
  if (std::fflush(stdout) != 0 && !code) {  // the summary could not be written (a full disk, a closed pipe)
    std::fprintf(stderr, "hil_bench: error: writing the summary to stdout failed (%s)\n", std::strerror(errno));
    code = 1;
  }
  return code;
}
