// The HDL program images gen writes, read into memory: what the Verilator wrappers
// (verilator/amb_controller_model.h, plant_emulator_model.h) and the bench's gain schedule take,
// so that neither knows gen's file formats.
//
//   controller: <model>/controller/<variant>/lanes<N>/ program.json (names, lanes, prog_depth,
//               compensated) + prog_lane<n>.memh (gen/controller_programs.py)
//   plant emulator: <model>/plant_emulator/lanes<N>/ program.json (names, lane lengths, predicted
//               clocks; gen/emit.py) - the Verilated build reads its .memh itself ($readmemh)
//
// Errors: ModelError naming the file, the key, the problem and the fix (a .memh that cannot be
// read or has the wrong depth: the file and "<memh>").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "model/model_error.h"

namespace amb::model {

// One controller program image: a design's variant compiled for `lanes()` MAC lanes.
struct ControllerProgram {
  std::string dir;                                // the image folder (for messages)
  std::string variant;
  std::vector<std::string> states, inputs, outputs;
  bool compensated = false;                       // outputs are F_r (4) + x_b (4)
  std::vector<std::vector<uint64_t>> lane_words;  // every lane's prog_depth instruction words

  int lanes() const { return static_cast<int>(lane_words.size()); }
  int depth() const { return lane_words.empty() ? 0 : static_cast<int>(lane_words.front().size()); }
  uint64_t words() const;           // lanes() * depth()
  uint64_t word(uint64_t n) const;  // n-th word of the stream: lane n / depth, address n % depth
};

// <model_dir>/controller/<variant>/lanes<lanes>.
std::string controller_program_dir(const std::string& model_dir, const std::string& variant, int lanes);
// Reads <dir>/program.json and its prog_lane<n>.memh for a build of `lanes` lanes, each holding
// its share of the contract's program bank (config/hardware.toml mac_engine.controller_program_depth
// / lanes words).
ControllerProgram read_controller_program(const std::string& dir, int lanes);

// The plant emulator's program (its names and the figures gen predicted).
struct PlantProgram {
  std::string dir;
  std::vector<std::string> states, inputs, outputs;
  std::vector<int> lane_lengths;  // one per lane: the lane count of the build
  int nonzero_coefficients = 0;
  int pipeline_overhead = 0;
  int clocks_predicted = 0;
  int outputs_ready_clock = 0;
  int padding = 0;
  int lanes() const { return static_cast<int>(lane_lengths.size()); }
};

// Reads <dir>/program.json of a plant emulator image compiled for `lanes` lanes.
PlantProgram read_plant_program(const std::string& dir, int lanes);

}  // namespace amb::model
