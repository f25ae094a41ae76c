// controller_vectors: stimulus and the golden controller's answer for a second simulator (Icarus,
// tests/hdl_controller/iverilog_controller_sim.py). One controller variant, one interpolator, one
// lane count: amb::golden::ControllerModel (golden MAC engine + golden interpolator + the
// controller's sequencing, host/golden/controller_model.h) runs SAMPLES samples from cleared
// states, and every DAC write (clock offset from the tick, channel, word) and the clock counters of
// every sample are written down.
//
// Inputs: the first half of the samples are moderate words (ADC within +-2^-6 pu, references
// in steps of 2^-8 pu held 16 samples; the compensation as program.json says), the second half
// full-scale random words with the compensation switched at random (saturating rows, interpolator
// clamps and limits, programs that do not match the switch), as the Verilated bit-exact suite's
// random segment.
//
//   controller_vectors --images DIR --tables DIR --method sum_of_areas|quadratic --samples N
//                      --seed S --out DIR [--swap-images DIR2 --swap-sample K [--swap-back-sample K2]]
//
// With --swap-images the image DIR2 is written into the shadow bank from the start (the HDL bench
// writes its non-zero words through the program port while the first samples run) and a swap is
// requested during the work of sample K: by the boundary rule it takes effect from sample K + 1.
// A second request in sample K2 > K brings the first set back (the shadow then holds it).
// DIR (--images) is build/model/controller/<variant>/lanes<L> (program.json, prog_lane<n>.memh).
// Writes OUT/stimulus.memh (one sample a line: {compensation, ref[3..0], adc[3..0]}, 24-bit words,
// 49 hex digits), OUT/expected.txt ("d k offset channel word" per DAC write, "s k compute
// adc_to_dac mac" per sample) and OUT/meta.txt (lanes, samples, writes and counter totals).
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include "golden/controller_model.h"
#include "golden/fixed_point.h"

namespace {

using amb::golden::ControllerInterpolator;
using amb::golden::ControllerModel;

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "controller_vectors: " << why
            << " (usage: controller_vectors --images DIR --tables DIR --method sum_of_areas|quadratic --samples N"
               " --seed S --out DIR)\n";
  std::exit(2);
}

std::string hex24(int64_t w) {
  char s[8];
  std::snprintf(s, sizeof s, "%06llx", static_cast<unsigned long long>(amb::fx::to_word(w, 24)));
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  std::string images, tables, method = "sum_of_areas", out;
  std::string swap_images;
  int samples = 0, swap_sample = -1, swap_back_sample = -1;
  uint64_t seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) usage(a + " needs a value");
    const std::string v = argv[++i];
    if (a == "--images") images = v;
    else if (a == "--tables") tables = v;
    else if (a == "--method") method = v;
    else if (a == "--samples") samples = std::stoi(v);
    else if (a == "--seed") seed = std::stoull(v);
    else if (a == "--out") out = v;
    else if (a == "--swap-images") swap_images = v;
    else if (a == "--swap-sample") swap_sample = std::stoi(v);
    else if (a == "--swap-back-sample") swap_back_sample = std::stoi(v);
    else usage("unknown option " + a);
  }
  if (images.empty() || tables.empty() || out.empty()) usage("--images, --tables and --out are required");
  if (samples < 3) usage("--samples must be at least 3");
  if (method != "sum_of_areas" && method != "quadratic") usage("--method must be sum_of_areas or quadratic");
  if (!swap_images.empty() && (swap_sample < 1 || swap_sample >= samples))
    usage("--swap-sample must lie in 1 .. samples - 1 with --swap-images");
  if (swap_back_sample != -1 && (swap_images.empty() || swap_back_sample <= swap_sample || swap_back_sample >= samples))
    usage("--swap-back-sample must lie in --swap-sample + 1 .. samples - 1");
  const ControllerInterpolator interp =
      method == "quadratic" ? ControllerInterpolator::kQuadratic : ControllerInterpolator::kSumOfAreas;
  try {
    std::ifstream pj(images + "/program.json");
    if (!pj) usage(images + "/program.json is missing (build the model: cmake --build BUILD --target model)");
    const nlohmann::json program = nlohmann::json::parse(pj);
    amb::golden::MacLayout layout;   // as hdl/amb_controller.sv: two banks of prog_depth words a lane
    layout.lanes = program.at("lanes").get<int>();
    layout.prog_depth = program.at("prog_depth").get<int>();
    layout.index_bits = program.at("index_bits").get<int>();
    layout.prog_banks = 2;
    const bool compensated = program.at("compensated").get<bool>();
    ControllerModel golden(layout, interp, amb::golden::make_interpolation(interp, tables));
    golden.load_program_dir(images);
    golden.clear_states();
    if (!swap_images.empty()) golden.load_program_shadow_dir(swap_images);

    std::ofstream stim(out + "/stimulus.memh"), expected(out + "/expected.txt"), meta(out + "/meta.txt");
    if (!stim || !expected || !meta) usage("cannot write into " + out);
    std::mt19937_64 rng(seed);
    std::uniform_int_distribution<int64_t> full(amb::fx::min_of(24), amb::fx::max_of(24));
    std::uniform_int_distribution<int64_t> moderate(-(int64_t{1} << 16), int64_t{1} << 16);
    std::uniform_int_distribution<int64_t> step(-8, 8);
    const int moderate_samples = samples / 2;
    std::array<int64_t, 4> ref{};
    long writes = 0, mac_sat = 0, interp_sat = 0, clamps = 0, missing = 0, compensated_samples = 0;
    for (int k = 0; k < samples; ++k) {
      std::array<int64_t, 4> adc{};
      bool on = compensated;
      if (k < moderate_samples) {
        if (k % 16 == 0)
          for (auto& r : ref) r = step(rng) << 14;   // steps of 2^-8 pu
        for (auto& a : adc) a = moderate(rng);
      } else {
        for (auto& a : adc) a = full(rng);
        for (auto& r : ref) r = full(rng);
        on = (rng() & 1u) != 0;
      }
      golden.set_compensation(on);
      compensated_samples += on;
      stim << (on ? '1' : '0');
      for (int j = 3; j >= 0; --j) stim << hex24(ref[j]);
      for (int j = 3; j >= 0; --j) stim << hex24(adc[j]);
      stim << '\n';
      const auto g = golden.step(adc, ref);
      for (const auto& d : g.dac_writes) expected << "d " << k << ' ' << d.offset << ' ' << d.channel << ' ' << d.word << '\n';
      expected << "s " << k << ' ' << g.compute_clocks << ' ' << g.adc_to_dac_clocks << ' ' << g.mac_clocks << '\n';
      writes += static_cast<long>(g.dac_writes.size());
      mac_sat += g.mac_saturations;
      interp_sat += g.interp_saturations;
      clamps += g.interp_clamps;
      missing += g.dac_missing;
      // a request during sample k's work waits for its end edge
      if ((k == swap_sample || k == swap_back_sample) && !swap_images.empty()) golden.request_swap();
    }
    meta << "lanes " << layout.lanes << "\nprog_depth " << layout.prog_depth << "\ncompensated " << int(compensated)
         << "\nsamples " << samples << "\ncompensated_samples " << compensated_samples << "\ndac_writes " << writes
         << "\nmac_saturations " << mac_sat << "\ninterp_saturations " << interp_sat << "\ninterp_clamps " << clamps
         << "\ndac_missing " << missing << "\nswaps " << (swap_images.empty() ? 0 : swap_back_sample < 0 ? 1 : 2)
         << "\nswap_sample " << swap_sample << "\nswap_back_sample " << swap_back_sample << '\n';
    std::printf("controller_vectors: %d samples, %ld DAC writes, saturations mac/interp %ld/%ld, clamps %ld, "
                "missing %ld -> %s\n", samples, writes, mac_sat, interp_sat, clamps, missing, out.c_str());
  } catch (const std::exception& e) {
    std::cerr << "controller_vectors: " << images << ": " << e.what() << "\n";
    return 1;
  }
  return 0;
}
