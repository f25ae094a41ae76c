// The float reference of the FPGA controller (amb::controller): the same discrete controller as
// hdl/amb_controller.sv runs, in double precision (Eigen), from the same variant systems of
// build/model/controller.json, so that the HDL's fixed-point result can be compared with what
// the design intended. Per-unit in, per-unit out, one step() per sample:
//
//   y[k]     = C x[k] + D u[k],   u[k] = [x_m[k] (4 sensor axes), x_ref[k] (4)]
//   x[k+1]   = A x[k] + B u[k]
//   i_c[k]   = y[k] (i_c, 4 bearing axes)    or, for a compensated variant (y = [F_r, x_b]) with
//              the compensation on, i_c[j] = i(F_r[j], x_b[j]) from the float inverse table
//
// The inverse nonlinearity i(F, x) is the float table the HDL's images are quantised from
// (build/model/actuator.json, "tables"): the sum of areas (bilinear on the 30 x 50 breakpoints) or
// the piecewise 2nd-order surfaces (30 x 30 pieces), evaluated in double exactly as
// gen/actuator_tables.py does (edge cell outside the range, fractions clamped to [0, 1], output
// limited to +-1 pu). With the compensation off the controller's first 4 outputs go to the DAC
// unchanged, as in the HDL.
//
// The files are read by host/model (model/controller_model.h); bad input files give
// model::ModelError (ConfigError here) with one line "FILE: KEY: problem (fix)".
#pragma once
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "amb_contract.h"
#include "model/controller_model.h"

namespace amb::controller {

using ConfigError = model::ModelError;
using ControllerSystem = model::ControllerSystem;  // one discrete per-unit system of controller.json
using InverseMethod = model::InverseMethod;

// One-file shorthands of model::ControllerFile: the variant names of controller.json (its
// "variants" list, else every object with A, B, C, D), and one variant's system.
std::vector<std::string> variant_names(const std::string& controller_json);
ControllerSystem load_system(const std::string& controller_json, const std::string& variant);

// The float inverse nonlinearity i_c(F, x) in per-unit.
class InverseTable {
 public:
  explicit InverseTable(const model::InverseTableData& table);
  static InverseTable load(const std::string& actuator_json, InverseMethod method) {
    return InverseTable(model::read_inverse_table(actuator_json, method));
  }
  InverseMethod method() const { return method_; }
  // Current (pu, limited to +-output_limit) for a force reference and a position (pu).
  double current(double force_pu, double position_pu) const;
  // Largest |di/dF| and |di/dx| over the table (pu/pu): Lipschitz constants of current().
  double max_force_slope() const { return max_force_slope_; }
  double max_position_slope() const { return max_position_slope_; }
  // Largest |i11 - i12 - i21 + i22| over the cells (sum of areas; 0 for surfaces): how much an
  // error in the area weights (which sum to 1) can move the current.
  double max_mixed_difference() const { return max_mixed_difference_; }
  double position_lo() const { return x_.front(); }
  double position_hi() const { return x_.back(); }
  double force_lo() const { return f_.front(); }
  double force_hi() const { return f_.back(); }

 private:
  InverseMethod method_ = InverseMethod::kSumOfAreas;
  std::vector<double> x_, f_;            // breakpoints (sum of areas) or piece edges (surfaces)
  std::vector<double> values_;           // current[ix * nf + iy], or coeffs[(ix * pf + iy) * 5 + k]
  double limit_ = 1.0;
  double max_force_slope_ = 0.0, max_position_slope_ = 0.0, max_mixed_difference_ = 0.0;
};

class FloatController {
 public:
  static constexpr int kAxes = contract::kAxes;

  FloatController(ControllerSystem system, std::optional<InverseTable> inverse = std::nullopt);
  // <model_dir>/controller.json (variant) and, for a compensated variant, <model_dir>/actuator.json.
  static FloatController load(const std::string& model_dir, const std::string& variant,
                              InverseMethod method = InverseMethod::kSumOfAreas);
  // The same from named files: a controller.json (e.g. a design of the speed schedule,
  // build/model/controller_schedule/<rpm>/controller.json) and the actuator.json of its inverse.
  static FloatController load_files(const std::string& controller_json, const std::string& actuator_json,
                                    const std::string& variant, InverseMethod method = InverseMethod::kSumOfAreas);

  const ControllerSystem& system() const { return system_; }
  bool compensated() const { return system_.compensated(); }
  void set_compensation(bool on);   // only a compensated variant can switch it on (default on)
  bool compensation() const { return compensation_; }
  const std::optional<InverseTable>& inverse() const { return inverse_; }

  void reset() { x_.setZero(); }
  const Eigen::VectorXd& state() const { return x_; }
  void set_state(const Eigen::VectorXd& x);

  // One sample: returns the 4 DAC values i_c[k] (pu); outputs() holds y[k].
  Eigen::Vector4d step(const Eigen::Vector4d& x_m, const Eigen::Vector4d& x_ref);
  const Eigen::VectorXd& outputs() const { return y_; }

 private:
  ControllerSystem system_;
  std::optional<InverseTable> inverse_;
  bool compensation_ = false;
  Eigen::VectorXd x_, y_, u_;
};

}  // namespace amb::controller
