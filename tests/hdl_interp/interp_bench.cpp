// interp_bench: runs the Verilated force-field interpolators for the gate report.
//
//   interp_bench latency --model-dir build/model --out FILE.json
//       batches of 1 and 5 requests through each interpolator (several different batches; the
//       largest HDL clock counter is kept) -> {"bilinear": {"latency_1", "latency_5"},
//       "quadratic": {...}}
//   interp_bench run --method bilinear|quadratic --table-dir DIR --in REQ.bin --out RES.bin
//       REQ.bin: int32 little-endian pairs (position word, force word), Q1.22;
//       RES.bin: int32 per request: the current word (Q1.22) | clamped << 24 | saturated << 25
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "interp_models.h"

namespace {

using amb::hdl::InterpMethod;

int latency(const std::string& model_dir, const std::string& out_path) {
  nlohmann::json out;
  for (const InterpMethod m : {InterpMethod::kBilinear, InterpMethod::kQuadratic}) {
    const std::string name = amb::hdl::to_string(m);
    auto hdl = amb::hdl::make_interp_model(m, model_dir + "/interp/" + name);
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> x(-0.5, 0.5), f(-1.0, 1.0);
    unsigned worst1 = 0, worst5 = 0;
    for (int trial = 0; trial < 8; ++trial) {
      std::vector<amb::hdl::InterpRequest> five;
      for (unsigned axis = 0; axis < 5; ++axis) five.push_back({x(rng), f(rng), axis});
      const auto one = hdl->run_batch(std::vector<amb::hdl::InterpRequest>{five[0]});
      const auto all = hdl->run_batch(five);
      if (one.clocks != one.observed_clocks || all.clocks != all.observed_clocks) {
        std::cerr << "interp_bench: " << name << ": HDL clock counter disagrees with the clocks at the ports\n";
        return 1;
      }
      worst1 = std::max(worst1, one.clocks);
      worst5 = std::max(worst5, all.clocks);
    }
    out[name] = {{"latency_1", worst1}, {"latency_5", worst5}};
    std::printf("%s: 1 request %u clocks, 5 requests %u clocks\n", name.c_str(), worst1, worst5);
  }
  std::ofstream(out_path) << out.dump(1) << "\n";
  return 0;
}

int run(const std::string& method, const std::string& table_dir, const std::string& in_path,
        const std::string& out_path) {
  const InterpMethod m = method == "bilinear" ? InterpMethod::kBilinear : InterpMethod::kQuadratic;
  std::ifstream in(in_path, std::ios::binary);
  if (!in) {
    std::cerr << "interp_bench: cannot read " << in_path << "\n";
    return 2;
  }
  std::vector<int32_t> raw;
  int32_t w;
  while (in.read(reinterpret_cast<char*>(&w), sizeof w)) raw.push_back(w);
  if (raw.size() % 2 != 0) {
    std::cerr << "interp_bench: " << in_path << ": odd number of words (pairs of position, force expected)\n";
    return 2;
  }
  std::vector<amb::hdl::InterpWordRequest> requests(raw.size() / 2);
  for (size_t i = 0; i < requests.size(); ++i) requests[i] = {raw[2 * i], raw[2 * i + 1], 0};
  auto hdl = amb::hdl::make_interp_model(m, table_dir);
  const auto results = hdl->run_all(requests, 250);
  std::ofstream out(out_path, std::ios::binary);
  for (const auto& r : results) {
    const uint32_t word = (static_cast<uint32_t>(r.current_word) & 0xFFFFFFu) | (uint32_t{r.clamped} << 24) |
                          (uint32_t{r.saturated} << 25);
    out.write(reinterpret_cast<const char*>(&word), sizeof word);
  }
  std::printf("%s: %zu requests in %llu clocks\n", method.c_str(), requests.size(),
              static_cast<unsigned long long>(hdl->clocks()));
  return out ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Verilated force-field interpolators: latency and dense-grid runs for the gates"};
  app.require_subcommand(1);
  std::string model_dir, out, method, table_dir, in;
  auto* lat = app.add_subcommand("latency", "batches of 1 and 5 requests, HDL clock counters");
  lat->add_option("--model-dir", model_dir, "build/model")->required();
  lat->add_option("--out", out, "JSON file")->required();
  auto* runc = app.add_subcommand("run", "run a file of requests through one interpolator");
  runc->add_option("--method", method)->required()->check(CLI::IsMember({"bilinear", "quadratic"}));
  runc->add_option("--table-dir", table_dir)->required();
  runc->add_option("--in", in, "int32 pairs (position, force), Q1.22")->required();
  runc->add_option("--out", out, "int32 per request")->required();
  CLI11_PARSE(app, argc, argv);
  try {
    if (*lat) return latency(model_dir, out);
    return run(method, table_dir, in, out);
  } catch (const std::exception& e) {
    std::cerr << "interp_bench: " << e.what() << "\n";
    return 1;
  }
}
