// The controller artefacts of gen (build/model): controller.json (the discrete per-unit controller
// variants, gen/controller_system.py), actuator.json's float inverse tables ("tables",
// gen/actuator_tables.py) and controller_schedule/schedule.json (the designs of the speed
// schedule). Errors: ModelError, "<file>: <key>: <problem> (<fix>)".
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "model/model_error.h"

namespace amb::model {

class JsonFile;

// One discrete per-unit controller system of controller.json.
struct ControllerSystem {
  std::string variant;
  std::vector<std::string> states, inputs, outputs;
  Eigen::MatrixXd A, B, C, D;
  double ts_s = 0.0;
  bool compensated() const;  // outputs F_r (4) then x_b (4)
};

// controller.json, parsed once; a variant's system is checked when it is asked for.
class ControllerFile {
 public:
  static ControllerFile read(const std::string& controller_json);
  const std::string& path() const { return path_; }
  // The variant names: its "variants" list (else every object with A, B, C, D).
  std::vector<std::string> variants() const;
  ControllerSystem system(const std::string& variant) const;
  // bases.state_scale of `variant` (the Q1.22 scale of every state; empty when the file has none).
  std::vector<double> state_scale(const std::string& variant) const;

 private:
  std::string path_;
  std::shared_ptr<const JsonFile> file_;
};

enum class InverseMethod { kSumOfAreas, kQuadratic };

// The float inverse nonlinearity i_c(F, x) of actuator.json "tables", per unit.
struct InverseTableData {
  InverseMethod method = InverseMethod::kSumOfAreas;
  std::vector<double> x, f;    // breakpoints (sum of areas) or piece edges (surfaces)
  Eigen::MatrixXd current;     // sum of areas: current(ix, iF) at the breakpoints
  std::vector<double> coeffs;  // surfaces: c0..c4 of piece (ix, iF) at [(ix * pieces_F + iF) * 5 + k]
  double limit_pu = 1.0;       // output_limit_pu
};
InverseTableData read_inverse_table(const std::string& actuator_json, InverseMethod method);

// One controller design of the speed schedule.
struct ScheduledDesign {
  double speed_rpm = 0.0;
  std::string dir;  // model_dir, or model_dir/controller_schedule/<rpm>
};
// Every design of `variant` in <model_dir>/controller_schedule/schedule.json, in the file's order
// (none without the file).
std::vector<ScheduledDesign> read_controller_schedule(const std::string& model_dir, const std::string& variant);

}  // namespace amb::model
