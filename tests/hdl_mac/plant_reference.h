// The plant emulator's system in double precision (plant.json, key "emulator") and the
// coefficients its program images really hold (decoded from the .memh words), for the latency,
// bit-exactness and accuracy tests.
#pragma once
#include <string>
#include <vector>

#include <Eigen/Dense>

namespace amb::test {

struct PlantSystem {
  Eigen::MatrixXd A, B, C, D;   // discrete, per unit
  std::vector<std::string> states, inputs, outputs;
  double ts_s = 0.0;
};

// build/model/plant.json; throws std::runtime_error naming the file and key when it is missing.
PlantSystem load_plant_system(const std::string& plant_json);

// A, B, C, D as the engine computes with them: decoded from image_dir/prog_lane<n>.memh, in
// per-unit (coefficient words * 2^-22). Throws if a word is not part of a (state|output) row over
// (state|input) sources, or if a coefficient appears twice.
struct ImageSystem {
  Eigen::MatrixXd A, B, C, D;
  int nonzero_coefficients = 0;   // instructions with a non-zero coefficient
  int instructions = 0;           // all lanes, including no-ops
};
ImageSystem decode_plant_images(const std::string& image_dir, int lanes, int n_states, int n_inputs,
                                int n_outputs);

}  // namespace amb::test
