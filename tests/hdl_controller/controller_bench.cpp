#include "controller_bench.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include "golden/fixed_point.h"

namespace amb::test {

namespace {

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open (build the model: cmake --build build --target model)");
  return nlohmann::json::parse(in);
}

Eigen::MatrixXd to_matrix(const nlohmann::json& j) {
  const auto rows = static_cast<Eigen::Index>(j.size());
  const auto cols = rows ? static_cast<Eigen::Index>(j[0].size()) : 0;
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index r = 0; r < rows; ++r)
    for (Eigen::Index c = 0; c < cols; ++c) m(r, c) = j[r][c].get<double>();
  return m;
}

constexpr double kHalfLsb = 0.5 * kLsb;          // 2^-23: nearest rounding of a Q22 word or coefficient
constexpr double kEntryHalfLsb = 1.0 / (1 << 17); // half an LSB of the Q2.16 table entries

// Row bound of one engine row (write-back rounding + coefficient quantisation):
// |row_hdl - row_float| <= 2^-23 (1 + sum over the row's non-zero coefficients of |operand|).
double row_bound(const Eigen::RowVectorXd& left, const Eigen::VectorXd& x, const Eigen::RowVectorXd& right,
                 const Eigen::VectorXd& u) {
  double s = 1.0;
  for (Eigen::Index j = 0; j < left.size(); ++j)
    if (left[j] != 0.0) s += std::abs(x[j]);
  for (Eigen::Index j = 0; j < right.size(); ++j)
    if (right[j] != 0.0) s += std::abs(u[j]);
  return kHalfLsb * s;
}

// Error (pu) between the HDL's cell coordinate of a value and the float evaluator's, for one
// axis of interp_tables.json (see tests/hdl_controller/test_controller_accuracy.cpp).
double coordinate_error_pu(const nlohmann::json& axis) {
  const double lo = axis.at("lo_pu").get<double>(), hi = axis.at("hi_pu").get<double>();
  const double cells = axis.at("cells").get<double>();
  const double span_offsets = static_cast<double>(axis.at("edge_word").get<int64_t>());  // ~ (hi - lo) / 2^-15
  const double lo_w = static_cast<double>(axis.at("lo_word").get<int64_t>());
  const double span_exact = (std::round(hi / kLsb) - lo_w) / 128.0;
  const double s_exact = cells * std::ldexp(1.0, 26) / span_exact;
  const double sigma = std::abs(axis.at("scale_word").get<double>() - s_exact);
  const double limit = axis.at("limit_word").get<double>();
  const double cells_err = (1.5 * (s_exact + sigma) + limit * sigma) / std::ldexp(1.0, 26) + std::ldexp(1.0, -16);
  (void)span_offsets;
  return cells_err * (hi - lo) / cells + 2.0 * kHalfLsb;
}

// The free-running difference of two closed loops, HDL + plant and float + plant, excited alike.
// With the HDL written as the float controller plus per-sample perturbations v[k] =
// [ADC rounding (4); state rows (n); output rows (p)], every |v_q[k]| <= delta_q:
//   ADC      2^-23                                         (nearest word)
//   row i    2^-23 (1 + sum_{j: M_ij != 0} max|operand_j|) (write-back rounding + coefficient
//                                                           quantisation, <= 2^-23 each)
// the error obeys the linear closed loop e[k+1] = A_cl e[k] + G v[k], eps[k] = C_cl e[k] + H v[k],
//   A_cl = [[A_p + B_p D_m C_p, B_p C], [B_m C_p, A]],  G = [[B_p D_m, 0, B_p], [B_m, I, 0]],
//   C_cl = [D_m C_p, C],  H = [D_m, 0, I]
// (B_p: plant current inputs, B_m / D_m: the controller's x_m columns), so
//   |eps_m[k]| <= sum_{l >= 0} |C_cl A_cl^l G|_m delta + |H|_m delta.
struct PropagatedBound {
  double bound = 0;
  double spectral_radius = 0;
};

PropagatedBound propagated_bound(const controller::ControllerSystem& sys, const LinearPlant& plant,
                                 const Eigen::VectorXd& x_max, const Eigen::VectorXd& u_max) {
  const auto np = plant.A().rows(), nc = sys.A.rows(), p = sys.C.rows();
  const Eigen::MatrixXd Bp = plant.B().leftCols(kAxes);
  const Eigen::MatrixXd& Cp = plant.C();
  const Eigen::MatrixXd Bm = sys.B.leftCols(kAxes), Dm = sys.D.leftCols(kAxes);
  const auto N = np + nc, Q = kAxes + nc + p;
  Eigen::MatrixXd A(N, N), G = Eigen::MatrixXd::Zero(N, Q), C(p, N), H = Eigen::MatrixXd::Zero(p, Q);
  A << plant.A() + Bp * Dm * Cp, Bp * sys.C, Bm * Cp, sys.A;
  G.block(0, 0, np, kAxes) = Bp * Dm;
  G.block(0, kAxes + nc, np, p) = Bp;
  G.block(np, 0, nc, kAxes) = Bm;
  G.block(np, kAxes, nc, nc).setIdentity();
  C << Dm * Cp, sys.C;
  H.leftCols(kAxes) = Dm;
  H.rightCols(p).setIdentity();
  Eigen::VectorXd delta(Q);
  delta.head(kAxes).setConstant(kHalfLsb);
  for (Eigen::Index i = 0; i < nc; ++i) delta[kAxes + i] = row_bound(sys.A.row(i), x_max, sys.B.row(i), u_max);
  for (Eigen::Index i = 0; i < p; ++i) delta[kAxes + nc + i] = row_bound(sys.C.row(i), x_max, sys.D.row(i), u_max);

  PropagatedBound out;
  out.spectral_radius = Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues().cwiseAbs().maxCoeff();
  if (!(out.spectral_radius < 1.0)) {
    out.bound = std::numeric_limits<double>::infinity();   // the loop is unstable: no bound
    return out;
  }
  Eigen::VectorXd sum = H.cwiseAbs() * delta;
  Eigen::MatrixXd W = C;     // C_cl A_cl^l
  for (int l = 0; l < 400000; ++l) {
    const Eigen::VectorXd term = (W * G).cwiseAbs() * delta;
    sum += term;
    // geometric tail past l: term rho / (1 - rho); stop when it is negligible, and add it
    const double tail = term.maxCoeff() * out.spectral_radius / (1.0 - out.spectral_radius);
    if (l > 100 && tail < 1e-6 * sum.maxCoeff()) {
      sum.array() += tail;
      break;
    }
    W = W * A;
  }
  out.bound = sum.head(std::min<Eigen::Index>(p, kAxes)).maxCoeff();
  return out;
}

}  // namespace

std::string model_dir() { return AMB_MODEL_DIR; }
std::string image_dir(const std::string& variant) { return model::controller_program_dir(model_dir(), variant, 1); }
model::ControllerProgram controller_program(const std::string& variant) {
  return model::read_controller_program(image_dir(variant), 1);
}

int64_t adc_word(double value) {
  const double w = std::round(value / kLsb);
  return static_cast<int64_t>(std::clamp(w, static_cast<double>(fx::min_of(24)), static_cast<double>(fx::max_of(24))));
}

LinearPlant::LinearPlant(const std::string& plant_json) {
  const nlohmann::json j = read_json(plant_json);
  const auto& e = j.at("emulator");
  A_ = to_matrix(e.at("A"));
  B_ = to_matrix(e.at("B"));
  C_ = to_matrix(e.at("C"));
  const Eigen::MatrixXd D = to_matrix(e.at("D"));
  if (D.size() && D.cwiseAbs().maxCoeff() != 0.0)
    throw std::runtime_error(plant_json + ": emulator.D is not zero; the test loop assumes no feedthrough");
  if (B_.cols() < kAxes || C_.rows() != kAxes)
    throw std::runtime_error(plant_json + ": emulator must have inputs i_c (4) + disturbances and outputs x_m (4)");
  x_ = Eigen::VectorXd::Zero(A_.rows());
  u_ = Eigen::VectorXd::Zero(B_.cols());
}

void LinearPlant::step(const Eigen::Vector4d& i_c, const Eigen::Vector2d& disturbance) {
  u_.setZero();
  u_.head<4>() = i_c;
  for (int d = 0; d < std::min(2, disturbances()); ++d) u_[kAxes + d] = disturbance[d];
  x_ = A_ * x_ + B_ * u_;
}

Scenario::Scenario(uint64_t seed, double reference_pu, double disturbance_pu, double noise_rms_pu, int hold)
    : rng_(seed), reference_pu_(reference_pu), disturbance_pu_(disturbance_pu), noise_rms_pu_(noise_rms_pu),
      hold_(hold) {}

void Scenario::next() {
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  if (k_ % hold_ == 0 && k_ > 0) {
    // one random axis of the reference and one disturbance component change at a time
    const int axis = static_cast<int>(rng_() % kAxes);
    reference_[axis] = pu(adc_word(reference_pu_ * uniform(rng_)));
    const int d = static_cast<int>(rng_() % 2);
    disturbance_[d] = disturbance_pu_ * uniform(rng_);
  }
  for (int j = 0; j < kAxes; ++j) noise_[j] = noise_rms_pu_ * normal(rng_);
  ++k_;
}

Scenario default_scenario(uint64_t seed) { return Scenario(seed, 0.15, 0.15, 2.0e-3, 400); }

VariantProgram read_program(const std::string& variant) {
  const nlohmann::json j = read_json(image_dir(variant) + "/program.json");
  VariantProgram p;
  p.variant = variant;
  p.compensated = j.at("compensated").get<bool>();
  p.nonzero_coefficients = j.at("nonzero_coefficients").get<int>();
  p.clocks_predicted = j.at("cycles_predicted").get<int>();
  p.predicted_compute_clocks = j.at("predicted_compute_cycles").get<int>();
  return p;
}

std::vector<std::string> variants() {
  // Called while the test suites are instantiated: a missing or broken controller.json gives no
  // variants here (and the explicit check in every test binary fails with the reason).
  try {
    return controller::variant_names(model_dir() + "/controller.json");
  } catch (const std::exception&) {
    return {};
  }
}

std::string variants_problem() {
  try {
    const auto v = controller::variant_names(model_dir() + "/controller.json");
    return v.empty() ? model_dir() + "/controller.json: no controller variant (run gen control)" : "";
  } catch (const std::exception& e) {
    return e.what();
  }
}

void attach(verilated::AmbControllerModel& hdl, HdlSample& record) {
  hdl.on_dac_write([&record](const verilated::ControllerDacWrite& w) {
    record.dac_writes.push_back({w.offset(), w.channel, w.word});
  });
  hdl.on_sample_done([&record](const verilated::ControllerSampleReport& r) {
    record.compute_clocks = r.compute_clocks;
    record.adc_to_dac_clocks = r.adc_to_dac_clocks;
    record.mac_clocks = r.mac_clocks;
  });
}

golden::ControllerInterpolator golden_method(verilated::Interpolator method) {
  return method == verilated::Interpolator::kQuadratic ? golden::ControllerInterpolator::kQuadratic
                                                       : golden::ControllerInterpolator::kSumOfAreas;
}

controller::InverseMethod float_method(verilated::Interpolator method) {
  return method == verilated::Interpolator::kQuadratic ? controller::InverseMethod::kQuadratic
                                                       : controller::InverseMethod::kSumOfAreas;
}

golden::MacLayout controller_layout() {
  golden::MacLayout l;
  l.lanes = verilated::AmbControllerModel::kLanes;
  l.prog_depth = contract::controller_lane_depth(verilated::AmbControllerModel::kLanes);
  l.prog_banks = 2;   // amb_controller: active + shadow bank
  l.index_bits = 7;
  return l;
}

golden::ControllerModel golden_controller(const std::string& variant) {
  golden::ControllerModel g(controller_layout(), golden::ControllerInterpolator::kSumOfAreas,
                            golden::make_interpolation(golden::ControllerInterpolator::kSumOfAreas,
                                                       model_dir() + "/interp"));
  g.load_program_dir(image_dir(variant));
  g.clear_states();
  g.set_compensation(read_program(variant).compensated);
  return g;
}

AccuracyResult measure_accuracy(const std::string& variant, int samples, uint64_t seed,
                                verilated::Interpolator method) {
  using verilated::AmbControllerModel;
  AccuracyResult r;
  r.variant = variant;
  r.samples = samples;

  verilated::AmbControllerModel::Options options;
  options.interpolator = method;
  AmbControllerModel hdl(options);
  hdl.load_program(controller_program(variant));
  controller::FloatController shadow = controller::FloatController::load(model_dir(), variant, float_method(method));
  controller::FloatController reference = controller::FloatController::load(model_dir(), variant, float_method(method));
  const controller::ControllerSystem& sys = shadow.system();
  r.compensated = sys.compensated();
  hdl.set_compensation(r.compensated);
  const int n = static_cast<int>(sys.A.rows()), p = static_cast<int>(sys.C.rows());

  // Interpolation: Lipschitz constants of the float table and the implementation error.
  double slope_f = 0, slope_x = 0, coord_f = 0, coord_x = 0, implementation = 0;
  if (r.compensated) {
    const controller::InverseTable& t = *shadow.inverse();
    slope_f = t.max_force_slope();
    slope_x = t.max_position_slope();
    const nlohmann::json tables = read_json(model_dir() + "/interp/interp_tables.json");
    const std::string key = method == verilated::Interpolator::kQuadratic ? "quadratic" : "bilinear";
    coord_x = coordinate_error_pu(tables.at(key).at("axes").at("position"));
    coord_f = coordinate_error_pu(tables.at(key).at("axes").at("force"));
    implementation = kEntryHalfLsb + kEntryHalfLsb * t.max_mixed_difference() + kHalfLsb;
  }

  LinearPlant plant_hdl(model_dir() + "/plant.json"), plant_float(model_dir() + "/plant.json");
  Scenario scenario = default_scenario(seed);
  HdlSample record;
  attach(hdl, record);

  Eigen::VectorXd x_hat = Eigen::VectorXd::Zero(n), x_max = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd u(8), u_max = Eigen::VectorXd::Zero(8), y_hdl(p);
  const int reads = n + p;
  if (reads + 10 > 1000) throw std::logic_error("measure_accuracy: too many words to read a sample");
  hdl.set_enable(true);
  for (int k = 0; k < samples; ++k) {
    scenario.next();
    std::array<int64_t, kAxes> adc{}, ref{};
    const Eigen::Vector4d x_m = plant_hdl.output() + scenario.noise();
    for (int j = 0; j < kAxes; ++j) {
      adc[j] = adc_word(x_m[j]);
      ref[j] = adc_word(scenario.reference()[j]);
      hdl.set_adc_word(j, adc[j]);
      hdl.set_reference_word(j, ref[j]);
      u[j] = pu(adc[j]);
      u[kAxes + j] = pu(ref[j]);
    }
    u_max = u_max.cwiseMax(u.cwiseAbs());
    // the float reference from the HDL's x[k], with the HDL's input words
    const Eigen::VectorXd x_k = x_hat;
    shadow.set_state(x_k);
    const Eigen::Vector4d i_shadow = shadow.step(u.head<4>(), u.tail<4>());

    record = HdlSample{};
    hdl.advance_fast(kSampleClocks - 1000);
    Eigen::Vector4d dac;
    for (int j = 0; j < kAxes; ++j) dac[j] = pu(hdl.dac_word(j));
    for (int i = 0; i < p; ++i) y_hdl[i] = pu(hdl.output_word(i));
    for (int i = 0; i < n; ++i) x_hat[i] = pu(hdl.state_word(i));
    hdl.advance_fast(1000 - reads);
    x_max = x_max.cwiseMax(x_hat.cwiseAbs());
    r.max_output_pu = std::max(r.max_output_pu, y_hdl.cwiseAbs().maxCoeff());
    r.max_compute_clocks = std::max(r.max_compute_clocks, record.compute_clocks);
    r.max_adc_to_dac_clocks = std::max(r.max_adc_to_dac_clocks, record.adc_to_dac_clocks);
    r.min_adc_to_dac_clocks = std::min(r.min_adc_to_dac_clocks, record.adc_to_dac_clocks);

    // one-step bound of each DAC channel, from x[k] and u[k]
    for (int j = 0; j < kAxes; ++j) {
      double bound;
      if (!r.compensated) {
        bound = row_bound(sys.C.row(j), x_k, sys.D.row(j), u);
      } else {
        const double d_force = row_bound(sys.C.row(j), x_k, sys.D.row(j), u);
        const double d_position = row_bound(sys.C.row(kAxes + j), x_k, sys.D.row(kAxes + j), u);
        bound = slope_f * (d_force + coord_f) + slope_x * (d_position + coord_x) + implementation;
      }
      const double err = std::abs(dac[j] - i_shadow[j]);
      r.one_step_max_pu = std::max(r.one_step_max_pu, err);
      r.one_step_max_bound_pu = std::max(r.one_step_max_bound_pu, bound);
      r.one_step_min_margin_pu = std::min(r.one_step_min_margin_pu, bound - err);
      if (err > bound) ++r.one_step_violations;
    }

    // free running: the float loop
    const Eigen::Vector4d x_m_float = plant_float.output() + scenario.noise();
    const Eigen::Vector4d i_float = reference.step(x_m_float, scenario.reference());
    r.closed_loop_max_pu = std::max(r.closed_loop_max_pu, (dac - i_float).cwiseAbs().maxCoeff());
    plant_float.step(i_float, scenario.disturbance());
    plant_hdl.step(dac, scenario.disturbance());
  }
  r.max_state_pu = x_max.maxCoeff();
  if (!r.compensated) {
    const PropagatedBound b = propagated_bound(sys, plant_hdl, x_max, u_max);
    r.closed_loop_spectral_radius = b.spectral_radius;
    r.closed_loop_bound_pu = b.bound;
  }
  const verilated::ControllerCounters c = hdl.counters();
  r.mac_saturations = c.mac_saturations;
  r.interp_saturations = c.interp_saturations;
  r.interp_clamps = c.interp_clamps;
  r.overruns = c.overruns;
  r.dac_missing = c.dac_missing;
  return r;
}

}  // namespace amb::test
