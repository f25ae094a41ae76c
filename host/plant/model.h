// The plant model as the generator wrote it: build/model/plant.json (modal rotor (8), actuator,
// sensor filter, per-unit bases), force_field.json (the nonlinear force law F(i_c, x) on a grid)
// and bench_plant.json (config/bench_plant.toml validated: the plant's default options).
// The types only: host/model (model/plant_model.h, load_plant_model) reads the files, and a
// missing or malformed key, a NaN, or a matrix of the wrong size throws model::ModelError, whose
// what() is one line: "<file>: <key>: <problem> (<fix>)".
#pragma once

#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "amb_contract.h"
#include "model/model_error.h"

namespace amb::plant {

// A model file that is missing, malformed or inconsistent (one line: file, key, problem, fix).
using ModelError = model::ModelError;

constexpr int kAxes = contract::kAxes;  // bearing axes (A.x, A.y, B.x, B.y) and sensor axes (A.x, A.y, B.x, B.y)

// Names in plant.json order: the DAC words, coil currents and bearing forces follow kBearingAxes;
// the ADC words and sensor read-outs follow kSensorAxes.
inline const std::array<const char*, kAxes> kBearingAxes = {"bearing_a.x", "bearing_a.y", "bearing_b.x",
                                                            "bearing_b.y"};
inline const std::array<const char*, kAxes> kSensorAxes = {"sensor_a.x", "sensor_a.y", "sensor_b.x",
                                                           "sensor_b.y"};
inline const std::array<const char*, 4> kStations = {"sensor_a", "bearing_a", "bearing_b", "sensor_b"};

// Unbalance: mass x eccentricity at one station, rotating with the rotor.
struct Unbalance {
  std::string station = "bearing_a";  // one of kStations
  double mass_eccentricity_kg_m = 0.0;
  double phase_rad = 0.0;             // angle of the unbalance at t = 0, from +x toward +y
};

// How Plant::step() integrates (plant.h): classical RK4 on the whole nonlinear state, or the exact
// discrete transition of the linearised plant with the nonlinear force residual held over the step.
enum class StepMethod { kRk4, kTransition };
inline const char* step_method_name(StepMethod m) { return m == StepMethod::kTransition ? "transition" : "rk4"; }
// "rk4" | "transition"; false for anything else.
inline bool parse_step_method(const std::string& name, StepMethod* out) {
  if (name == "rk4") *out = StepMethod::kRk4;
  else if (name == "transition") *out = StepMethod::kTransition;
  else return false;
  return true;
}

// Everything the bench may change per run. PlantModel::defaults holds config/bench_plant.toml.
struct PlantOptions {
  uint64_t seed = 1;                  // noise seed: same seed, same bits
  int step_clocks = 500;              // integration step in 10 ns clocks
  StepMethod step_method = StepMethod::kRk4;  // integration.method: rk4 | transition (plant.h)
  bool linear_forces = false;         // true: F = k_i i_m + k_x x (eq. (2)) instead of the force field
  bool modulation_delay = true;       // pure delay of the current reference ahead of the loop (3)
  double process_force_std_n = 0.0;   // rms force noise per bearing axis, held over one sample Ts
  double measurement_std_m = 0.0;     // rms sensor noise, added after the sensor filter
  int adc_bits = 12;                  // ADC resolution over +-adc_range_pu
  double adc_range_pu = 1.0;
  int dac_bits = 16;                  // DAC (current reference) resolution over +-dac_range_pu
  double dac_range_pu = 1.0;
  bool touchdown = true;              // retainer bearings at both magnetic bearings
  double touchdown_clearance_m = 0.25e-3;
  double touchdown_stiffness_n_per_m = 5e7;
  double touchdown_damping_n_s_per_m = 1.5e4;
  bool gravity = false;               // -y, horizontal rotor; off in the paper's simulated tests
  double gravity_m_s2 = 9.81;
  double speed_rpm = 0.0;             // initial rotor speed (plant.json speed_rpm by default)
  std::vector<Unbalance> unbalance;   // at most 4 entries
};

// The force law F(i_c, x) of one bearing axis on a uniform grid (force_field.json).
struct ForceFieldTable {
  double current_start_a = 0.0, current_step_a = 0.0;
  int current_count = 0;
  double position_start_m = 0.0, position_step_m = 0.0;
  int position_count = 0;
  std::vector<double> force_n;  // row-major: [current index][position index]
};

struct PlantModel {
  // plant.json
  double ts_s = 0.0;        // controller sample period
  double clock_hz = 0.0;    // FPGA clock
  double speed_rpm = 0.0;   // speed the generator's linear model was built at
  double position_base_m = 0.0, current_base_a = 0.0, force_base_n = 0.0;  // per-unit bases (20)
  std::map<std::string, int> stations;  // name -> FE node
  int n_modes = 0;
  std::vector<std::string> mode_plane;  // "x" | "y"
  std::vector<std::string> mode_kind;   // "rigid" | "flexible"
  Eigen::VectorXd frequency_hz, damping_ratio;
  Eigen::MatrixXd mass, damping, gyroscopic, stiffness;  // modal (8); gyroscopic multiplies Omega (rad/s)
  std::map<std::string, Eigen::Matrix<double, 2, Eigen::Dynamic>> shapes;  // station -> rows x, y
  Eigen::Matrix<double, kAxes, Eigen::Dynamic> bearing_shapes, sensor_shapes;  // rows in axis order
  double current_stiffness = 0.0;   // k_i, eq. (2) (N/A)
  double position_stiffness = 0.0;  // k_x, eq. (2) (N/m)
  double bias_current_a = 0.0;
  Eigen::MatrixXd loop_a, loop_b, loop_c, loop_d;  // closed current loop (3), one axis, SI
  int filter_order = 1;
  double filter_cutoff_hz = 0.0;
  // force_field.json
  ForceFieldTable force_field;
  double modulation_delay_s = 0.0;
  double air_gap_m = 0.0;
  // bench_plant.json
  PlantOptions defaults;

  std::string plant_file, force_field_file, bench_file;  // where it came from (for messages)
};

}  // namespace amb::plant
