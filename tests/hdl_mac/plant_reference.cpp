#include "plant_reference.h"

#include <cmath>
#include <fstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "golden/mac_engine_model.h"

namespace amb::test {

namespace {

Eigen::MatrixXd matrix(const nlohmann::json& emu, const char* key, Eigen::Index rows, Eigen::Index cols,
                       const std::string& path) {
  if (!emu.contains(key)) throw std::runtime_error(path + ": emulator." + key + " missing");
  const auto& m = emu[key];
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(rows, cols);
  if (static_cast<Eigen::Index>(m.size()) != rows)
    throw std::runtime_error(path + ": emulator." + key + " has " + std::to_string(m.size()) + " rows, expected " +
                             std::to_string(rows));
  for (Eigen::Index r = 0; r < rows; ++r) {
    if (static_cast<Eigen::Index>(m[r].size()) != cols)
      throw std::runtime_error(path + ": emulator." + key + " row " + std::to_string(r) + " has the wrong length");
    for (Eigen::Index c = 0; c < cols; ++c) out(r, c) = m[r][c].get<double>();
  }
  return out;
}

}  // namespace

PlantSystem load_plant_system(const std::string& plant_json) {
  std::ifstream in(plant_json);
  if (!in)
    throw std::runtime_error(plant_json + ": missing; build the model first (cmake --build build --target model)");
  nlohmann::json j;
  in >> j;
  if (!j.contains("emulator")) throw std::runtime_error(plant_json + ": no key 'emulator'");
  const auto& emu = j["emulator"];
  PlantSystem p;
  p.states = emu.at("states").get<std::vector<std::string>>();
  p.inputs = emu.at("inputs").get<std::vector<std::string>>();
  p.outputs = emu.at("outputs").get<std::vector<std::string>>();
  const auto n = static_cast<Eigen::Index>(p.states.size());
  const auto m = static_cast<Eigen::Index>(p.inputs.size());
  const auto q = static_cast<Eigen::Index>(p.outputs.size());
  p.A = matrix(emu, "A", n, n, plant_json);
  p.B = matrix(emu, "B", n, m, plant_json);
  p.C = matrix(emu, "C", q, n, plant_json);
  p.D = matrix(emu, "D", q, m, plant_json);
  p.ts_s = j.at("ts_s").get<double>();
  return p;
}

ImageSystem decode_plant_images(const std::string& image_dir, int lanes, int n_states, int n_inputs,
                                int n_outputs) {
  golden::MacLayout lay;
  lay.lanes = lanes;
  ImageSystem s;
  s.A = Eigen::MatrixXd::Zero(n_states, n_states);
  s.B = Eigen::MatrixXd::Zero(n_states, n_inputs);
  s.C = Eigen::MatrixXd::Zero(n_outputs, n_states);
  s.D = Eigen::MatrixXd::Zero(n_outputs, n_inputs);
  Eigen::MatrixXi seen_x = Eigen::MatrixXi::Zero(n_states, n_states + n_inputs);
  Eigen::MatrixXi seen_y = Eigen::MatrixXi::Zero(n_outputs, n_states + n_inputs);
  const unsigned io = 1u << lay.index_bits, out_flag = 1u << (lay.index_bits - 1), index_mask = out_flag - 1;
  for (int lane = 0; lane < lanes; ++lane) {
    const std::string path = image_dir + "/prog_lane" + std::to_string(lane) + ".memh";
    const auto words = golden::read_memh(path, lay.instruction_bits(), lay.prog_depth);
    for (uint64_t w : words) {
      const golden::MacInstruction ins = golden::MacInstruction::decode(w, lay);
      ++s.instructions;
      if (ins.coefficient != 0) {
        ++s.nonzero_coefficients;
        int col;
        if (ins.source < static_cast<unsigned>(n_states)) col = static_cast<int>(ins.source);
        else if ((ins.source & io) && !(ins.source & out_flag) && (ins.source & index_mask) < static_cast<unsigned>(n_inputs))
          col = n_states + static_cast<int>(ins.source & index_mask);
        else throw std::runtime_error(path + ": source " + std::to_string(ins.source) + " is not a plant state or input");
        const double value = std::ldexp(static_cast<double>(ins.coefficient), -22);
        const bool output = (ins.destination & io) && (ins.destination & out_flag);
        const int row = static_cast<int>(output ? (ins.destination & index_mask) : ins.destination);
        if (output ? row >= n_outputs : (row >= n_states || (ins.destination & io)))
          throw std::runtime_error(path + ": destination " + std::to_string(ins.destination) + " is not a state or output");
        int& seen = output ? seen_y(row, col) : seen_x(row, col);
        if (seen++) throw std::runtime_error(path + ": coefficient (" + std::to_string(row) + ", " +
                                             std::to_string(col) + ") appears twice");
        if (output) (col < n_states ? s.C(row, col) : s.D(row, col - n_states)) = value;
        else (col < n_states ? s.A(row, col) : s.B(row, col - n_states)) = value;
      }
      if (ins.stop) break;
    }
  }
  return s;
}

}  // namespace amb::test
