// controller_gates_measure: the HDL part of build/reports/controller_gates.json.
//
//   controller_gates_measure --out FILE [--samples N] [--resources NAME=FILE.json ...] [--design-keys]
//
// Runs every variant of build/model/controller.json through the Verilated amb_controller in the
// closed loop of the accuracy test (sum-of-areas build) and writes, per variant key:
//   compute_cycles        largest compute + interpolation clocks of a sample (budget: 5000)
//   adc_to_dac_cycles     largest tick-to-last-DAC-write latency (clocks of 10 ns)
//   nonzero_coefficients  MACs of the compiled program (program.json)
//   hdl_vs_float_max_pu   largest |DAC_hdl - i_c,float| of the free-running loops (HDL + plant
//                         against float controller + plant, same scenario)
//   hdl_vs_float_bound_pu its propagated bound in pu; never null: the string "unstable" when the
//                         loop's spectral radius is not below 1 (the bound is infinite), "nonlinear
//                         loop" for a compensated variant (no propagated bound)
//   hdl_vs_float_spectral_radius  the HDL loop's spectral radius (linear variants; else null)
//   hdl_vs_float_one_step_max_pu / _one_step_bound_pu / one_step_violations: the per-sample check
//   samples, sample_clocks, mac_cycles_predicted, predicted_compute_cycles, interpolator
// and, with --design-keys (the control developer's part controller_gates.d/design.json does not
// provide them), closed_loop_stable and min_flexible_mode_damping from controller.json's
// "analysis" of each variant. --resources adds {"hdl_resources": {NAME: <yosys_resources.py JSON>}}.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "controller_bench.h"

namespace t = amb::test;
using nlohmann::json;

namespace {

int usage(const char* why) {
  std::fprintf(stderr, "controller_gates_measure: %s\nusage: controller_gates_measure --out FILE [--samples N] "
               "[--resources NAME=FILE.json ...] [--design-keys]\n", why);
  return 2;
}

json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  return json::parse(in);
}

}  // namespace

int main(int argc, char** argv) {
  std::string out;
  int samples = 10000;
  bool design_keys = false;
  std::vector<std::pair<std::string, std::string>> resources;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--out" && a + 1 < argc) {
      out = argv[++a];
    } else if (arg == "--samples" && a + 1 < argc) {
      samples = std::atoi(argv[++a]);
      if (samples < 100) return usage("--samples must be at least 100");
    } else if (arg == "--resources" && a + 1 < argc) {
      const std::string spec = argv[++a];
      const auto eq = spec.find('=');
      if (eq == std::string::npos) return usage("--resources wants NAME=FILE.json");
      resources.emplace_back(spec.substr(0, eq), spec.substr(eq + 1));
    } else if (arg == "--design-keys") {
      design_keys = true;
    } else {
      return usage(("unknown argument " + arg).c_str());
    }
  }
  if (out.empty()) return usage("--out is required");
  try {
    json doc = json::object();
    const json controllers = read_json(t::model_dir() + "/controller.json");
    for (const std::string& variant : t::variants()) {
      const t::VariantProgram program = t::read_program(variant);
      const t::AccuracyResult r = t::measure_accuracy(variant, samples, 4242);
      json v;
      v["compute_cycles"] = r.max_compute_clocks;
      v["adc_to_dac_cycles"] = r.max_adc_to_dac_clocks;
      v["nonzero_coefficients"] = program.nonzero_coefficients;
      v["hdl_vs_float_max_pu"] = r.closed_loop_max_pu;
      if (r.compensated) {
        v["hdl_vs_float_bound_pu"] = "nonlinear loop";
        v["hdl_vs_float_spectral_radius"] = nullptr;
      } else {
        v["hdl_vs_float_bound_pu"] =
            std::isfinite(r.closed_loop_bound_pu) ? json(r.closed_loop_bound_pu) : json("unstable");
        v["hdl_vs_float_spectral_radius"] = r.closed_loop_spectral_radius;
      }
      v["hdl_vs_float_one_step_max_pu"] = r.one_step_max_pu;
      v["hdl_vs_float_one_step_bound_pu"] = r.one_step_max_bound_pu;
      v["hdl_vs_float_one_step_violations"] = r.one_step_violations;
      v["hdl_saturations"] = r.mac_saturations + r.interp_saturations;
      v["hdl_overruns"] = r.overruns;
      v["samples"] = samples;
      v["sample_clocks"] = t::kSampleClocks;
      v["mac_cycles_predicted"] = program.clocks_predicted;
      v["predicted_compute_cycles"] = program.predicted_compute_clocks;
      v["interpolator"] = program.compensated ? "sum_of_areas" : "none";
      if (design_keys) {
        const json& analysis = controllers.at(variant).value("analysis", json::object());
        if (analysis.contains("closed_loop_stable")) v["closed_loop_stable"] = analysis["closed_loop_stable"];
        if (analysis.contains("min_flexible_mode_damping"))
          v["min_flexible_mode_damping"] = analysis["min_flexible_mode_damping"];
      }
      doc[variant] = v;
      std::printf("controller_gates_measure: %-22s compute %d clk, ADC-to-DAC %d clk, %d MACs, HDL vs float %.3g pu "
                  "(one step %.3g pu)\n",
                  variant.c_str(), r.max_compute_clocks, r.max_adc_to_dac_clocks, program.nonzero_coefficients,
                  r.closed_loop_max_pu, r.one_step_max_pu);
    }
    for (const auto& [name, path] : resources) doc["hdl_resources"][name] = read_json(path);
    std::ofstream f(out);
    if (!f) throw std::runtime_error(out + ": cannot write");
    f << doc.dump(1) << "\n";
  } catch (const std::exception& e) {
    std::fprintf(stderr, "controller_gates_measure: %s\n", e.what());
    return 1;
  }
  return 0;
}
