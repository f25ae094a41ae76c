// hil_bench_speed: the benchmark of the bench. Runs the `disturbance` scenario with the
// HDL in the loop for a fixed simulated time, in several configurations side by side, each
// --runs times (round robin, so machine load hits every configuration alike), and prints the
// medians: clocks/s, real-time factor, plant cost per step, and (of the median run) the share of the wall time in the
// Verilated model, the plant and the rest (scheduler, extensions). Ratios are of the same run.
//
//   hil_bench_speed [--duration 0.1] [--runs 5] [--configs cycle,skip,skip_lanes4] [--json FILE]
//   hil_bench_speed --record DIR --samples 20   ADC words and DAC writes for the Icarus peer
//
// Configurations: cycle = every clock evaluated (advance), skip = idle clocks skipped
// (advance_fast, same bits), skip_lanes4 = skipped and the 4-lane MAC build (other bits: the DAC
// words come earlier in the sample; see docs/speed.md); a suffix _transition (e.g.
// skip_lanes4_transition) = the same with the plant's transition step instead of RK4 (other bits).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "model/bundle.h"
#include "plant/model.h"
#include "speed_common.h"

using namespace amb::bench;
using namespace amb::bench::speed;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Config {
  std::string name;
  bool skip = false;
  int lanes = 1;
  std::string plant_method;  // "": the model's (rk4)
};

Config parse_config(const std::string& name) {
  const std::string suffix = "_transition";
  const bool transition = name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
  const std::string base = transition ? name.substr(0, name.size() - suffix.size()) : name;
  Config c{name, false, 1, transition ? "transition" : ""};
  if (base == "cycle") return c;
  if (base == "skip") { c.skip = true; return c; }
  if (base == "skip_lanes4") { c.skip = true; c.lanes = 4; return c; }
  if (base == "cycle_lanes4") { c.lanes = 4; return c; }
  throw std::invalid_argument("--configs " + name + ": not a configuration (choose cycle, skip, skip_lanes4, cycle_lanes4, "
                              "each optionally with _transition)");
}

// DIR/adc.memh: one line a sample, {ch3, ch2, ch1, ch0} as 24 hex digits (the testbench's
// $readmemh); DIR/dac_verilator.txt: "clock channel word" for every DAC write before the end.
int record(const amb::model::ModelBundle& bundle, const std::string& model_dir, const std::string& dir, int samples) {
  SpeedOptions o;
  o.model_dir = model_dir;
  o.duration_s = samples * 5e-5;
  o.skip_idle = false;
  o.record = true;
  const SpeedRun r = run_scenario(bundle, o);
  std::filesystem::create_directories(dir);
  std::ofstream adc(dir + "/adc.memh"), dac(dir + "/dac_verilator.txt");
  if (!adc || !dac) throw std::runtime_error(dir + ": cannot write the recording (check the folder)");
  const size_t n = std::min<size_t>(r.adc_words.size(), static_cast<size_t>(samples));
  for (size_t k = 0; k < n; ++k) {
    char line[32];
    const auto& w = r.adc_words[k];
    std::snprintf(line, sizeof line, "%06x%06x%06x%06x", w[3] & 0xffffff, w[2] & 0xffffff, w[1] & 0xffffff,
                  w[0] & 0xffffff);
    adc << line << "\n";
  }
  const uint64_t end = static_cast<uint64_t>(n) * kSampleClocks;
  size_t writes = 0;
  for (const DacWrite& w : r.dac_writes) {
    if (w.clock >= end) continue;
    dac << w.clock << " " << w.channel << " " << w.word << "\n";
    ++writes;
  }
  std::cout << "recorded " << n << " samples (" << end << " clocks), " << writes << " DAC writes, variant "
            << r.variant << " in " << dir << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hil_bench_speed: clocks/s and real-time factor of the HDL-in-the-loop disturbance run"};
  std::string model_dir = AMB_DEFAULT_MODEL_DIR, configs = "cycle,skip,skip_lanes4,skip_lanes4_transition", json_path, record_dir;
  double duration = 0.1;
  int runs = 5, samples = 20, plant_step = 0;
  app.add_option("--model", model_dir, "model folder")->capture_default_str();
  app.add_option("--duration", duration, "simulated seconds a run")->check(CLI::Range(0.001, 10.0))->capture_default_str();
  app.add_option("--runs", runs, "runs a configuration (the median is printed)")->check(CLI::Range(1, 99))->capture_default_str();
  app.add_option("--configs", configs, "comma-separated: cycle, skip, skip_lanes4, cycle_lanes4 (+ _transition: the plant's transition step)")->capture_default_str();
  app.add_option("--plant-step", plant_step, "plant integration step in clocks (0: the model's, 500); other results")
      ->check(CLI::Range(0, 5000));
  app.add_option("--json", json_path, "also write the medians to this JSON file");
  app.add_option("--record", record_dir, "record ADC words and DAC writes (clock by clock) into this folder and exit");
  app.add_option("--samples", samples, "samples to record")->check(CLI::Range(1, 100000))->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  try {
    const auto bundle = amb::model::ModelBundle::load(model_dir);
    if (!record_dir.empty()) return record(*bundle, model_dir, record_dir, samples);

    std::vector<Config> list;
    std::stringstream ss(configs);
    for (std::string c; std::getline(ss, c, ',');) list.push_back(parse_config(c));
    if (list.empty()) throw std::invalid_argument("--configs: give at least one configuration");

    struct Samples {
      std::vector<double> cps, rtf, plant_us, share_model, share_plant, share_rest;
      uint64_t evaluations = 0, clocks = 0, fallback_steps = 0;
      double peak_error_pu = 0.0;
    };
    std::vector<Samples> got(list.size());
    for (int i = 0; i < runs; ++i) {
      for (size_t c = 0; c < list.size(); ++c) {
        SpeedOptions o;
        o.model_dir = model_dir;
        o.duration_s = duration;
        o.skip_idle = list[c].skip;
        o.lanes = list[c].lanes;
        o.plant_step_clocks = plant_step;
        o.plant_method = list[c].plant_method;
        const SpeedRun r = run_scenario(*bundle, o);
        const SchedulerTiming& t = r.timing;
        Samples& s = got[c];
        s.cps.push_back(static_cast<double>(r.clocks) / t.total_s);
        s.rtf.push_back(static_cast<double>(r.clocks) / kClockHz / t.total_s);
        s.plant_us.push_back(1e6 * t.plant_s / static_cast<double>(std::max<uint64_t>(1, t.plant_steps)));
        s.share_model.push_back(t.controller_s / t.total_s);
        s.share_plant.push_back(t.plant_s / t.total_s);
        s.share_rest.push_back((t.total_s - t.controller_s - t.plant_s) / t.total_s);
        s.evaluations = r.counters.evaluations;
        s.clocks = r.clocks;
        s.fallback_steps = r.plant_fallback_steps;
        s.peak_error_pu = r.peak_error_pu;
      }
    }
    nlohmann::ordered_json out;
    out["scenario"] = "disturbance";
    out["duration_s"] = duration;
    out["runs"] = runs;
    out["plant_step_clocks"] = plant_step > 0 ? plant_step : bundle->plant().defaults.step_clocks;
    std::printf("disturbance, HDL in the loop, %.3f s simulated, plant step %d clocks, median of %d runs\n", duration,
                plant_step > 0 ? plant_step : bundle->plant().defaults.step_clocks, runs);
    std::printf("%-23s %12s %8s %10s %9s %7s %7s %7s\n", "config", "clocks/s", "RTF", "evals/clk", "plant us",
                "model", "plant", "rest");
    for (size_t c = 0; c < list.size(); ++c) {
      const Samples& s = got[c];
      // Shares of the median run (by clocks/s), so that they add up to 100 %.
      std::vector<size_t> order(s.cps.size());
      for (size_t i = 0; i < order.size(); ++i) order[i] = i;
      std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return s.cps[a] < s.cps[b]; });
      const size_t mid = order[order.size() / 2];
      const double eval_share = static_cast<double>(s.evaluations) / static_cast<double>(s.clocks);
      std::printf("%-23s %12.4g %8.3f %10.4f %9.3f %6.1f%% %6.1f%% %6.1f%%\n", list[c].name.c_str(), median(s.cps),
                  median(s.rtf), eval_share, median(s.plant_us), 100 * s.share_model[mid],
                  100 * s.share_plant[mid], 100 * s.share_rest[mid]);
      out["configs"][list[c].name] = {{"clocks_per_s", median(s.cps)},
                                      {"real_time_factor", median(s.rtf)},
                                      {"evaluations_per_clock", eval_share},
                                      {"plant_us_per_step", median(s.plant_us)},
                                      {"share_model", s.share_model[mid]},
                                      {"share_plant", s.share_plant[mid]},
                                      {"share_rest", s.share_rest[mid]},
                                      {"skip_idle", list[c].skip},
                                      {"lanes", list[c].lanes},
                                      {"plant_method", list[c].plant_method.empty() ? "rk4" : list[c].plant_method},
                                      {"sensor1_peak_error_pu", s.peak_error_pu}};
    }
    if (list.size() > 1) {
      const double base = median(got[0].cps);
      for (size_t c = 1; c < list.size(); ++c)
        std::printf("%s / %s: %.2fx\n", list[c].name.c_str(), list[0].name.c_str(), median(got[c].cps) / base);
    }
    // RK4 and the transition step side by side (same HDL configuration).
    for (size_t c = 0; c < list.size(); ++c) {
      if (list[c].plant_method.empty()) continue;
      for (size_t r = 0; r < list.size(); ++r) {
        if (!list[r].plant_method.empty() || list[r].skip != list[c].skip || list[r].lanes != list[c].lanes) continue;
        std::printf("plant step %s: rk4 %.3f us, transition %.3f us (%.2fx); RTF %.3f -> %.3f (%.2fx); sensor-one "
                    "peak error %.6f vs %.6f pu; %llu transition steps by RK4 near the retainers\n",
                    list[r].name.c_str(), median(got[r].plant_us), median(got[c].plant_us),
                    median(got[r].plant_us) / median(got[c].plant_us), median(got[r].rtf), median(got[c].rtf),
                    median(got[c].rtf) / median(got[r].rtf), got[r].peak_error_pu, got[c].peak_error_pu,
                    static_cast<unsigned long long>(got[c].fallback_steps));
      }
    }
    if (!json_path.empty()) {
      std::ofstream f(json_path);
      if (!f) throw std::runtime_error(json_path + ": cannot write (check the folder)");
      f << out.dump(2) << "\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "hil_bench_speed: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
