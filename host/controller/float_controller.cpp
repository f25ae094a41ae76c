#include "controller/float_controller.h"

#include <algorithm>
#include <cmath>

namespace amb::controller {

namespace {

// Cell index in [0, cells-1] and the local coordinate in [0, 1] on a uniform grid (gen's _locate).
std::pair<int, double> locate(const std::vector<double>& grid, double value) {
  const int cells = static_cast<int>(grid.size()) - 1;
  const double scaled = (value - grid.front()) / (grid.back() - grid.front()) * cells;
  const int index = std::clamp(static_cast<int>(std::floor(scaled)), 0, cells - 1);
  return {index, std::clamp(scaled - index, 0.0, 1.0)};
}

}  // namespace

std::vector<std::string> variant_names(const std::string& path) {
  return model::ControllerFile::read(path).variants();
}

ControllerSystem load_system(const std::string& path, const std::string& variant) {
  return model::ControllerFile::read(path).system(variant);
}

InverseTable::InverseTable(const model::InverseTableData& table)
    : method_(table.method), x_(table.x), f_(table.f), limit_(table.limit_pu) {
  if (method_ == InverseMethod::kSumOfAreas) {
    const Eigen::MatrixXd& cur = table.current;
    const int nx = static_cast<int>(x_.size()), nf = static_cast<int>(f_.size());
    values_.resize(static_cast<std::size_t>(nx) * nf);
    for (int a = 0; a < nx; ++a)
      for (int b = 0; b < nf; ++b) values_[static_cast<std::size_t>(a) * nf + b] = cur(a, b);
    const double dx = (x_.back() - x_.front()) / (nx - 1), df = (f_.back() - f_.front()) / (nf - 1);
    for (int a = 0; a < nx; ++a)
      for (int b = 0; b + 1 < nf; ++b) max_force_slope_ = std::max(max_force_slope_, std::abs(cur(a, b + 1) - cur(a, b)) / df);
    for (int a = 0; a + 1 < nx; ++a)
      for (int b = 0; b < nf; ++b) max_position_slope_ = std::max(max_position_slope_, std::abs(cur(a + 1, b) - cur(a, b)) / dx);
    for (int a = 0; a + 1 < nx; ++a)
      for (int b = 0; b + 1 < nf; ++b)
        max_mixed_difference_ = std::max(max_mixed_difference_,
                                         std::abs(cur(a, b) - cur(a, b + 1) - cur(a + 1, b) + cur(a + 1, b + 1)));
  } else {
    const int px = static_cast<int>(x_.size()) - 1, pf = static_cast<int>(f_.size()) - 1;
    values_ = table.coeffs;
    const double dx = (x_.back() - x_.front()) / px, df = (f_.back() - f_.front()) / pf;
    for (int a = 0; a < px; ++a) {
      for (int b = 0; b < pf; ++b) {
        const double* q = &values_[(static_cast<std::size_t>(a) * pf + b) * 5];
        // di/du = c1 + c3 v, di/dv = c2 + c3 u + 2 c4 v: extremes at the corners of the piece
        for (int corner = 0; corner < 4; ++corner) {
          const double u = corner & 1, v = (corner >> 1) & 1;
          max_position_slope_ = std::max(max_position_slope_, std::abs(q[1] + q[3] * v) / dx);
          max_force_slope_ = std::max(max_force_slope_, std::abs(q[2] + q[3] * u + 2 * q[4] * v) / df);
        }
      }
    }
  }
}

double InverseTable::current(double force_pu, double position_pu) const {
  const auto [ix, p] = locate(x_, position_pu);
  const auto [iy, q] = locate(f_, force_pu);
  double out;
  if (method_ == InverseMethod::kSumOfAreas) {
    const std::size_t nf = f_.size();
    const auto at = [&](int a, int b) { return values_[static_cast<std::size_t>(a) * nf + b]; };
    out = (1 - p) * (1 - q) * at(ix, iy) + (1 - p) * q * at(ix, iy + 1) + p * (1 - q) * at(ix + 1, iy) +
          p * q * at(ix + 1, iy + 1);
  } else {
    const std::size_t pf = f_.size() - 1;
    const double* c = &values_[(static_cast<std::size_t>(ix) * pf + iy) * 5];
    out = c[0] + c[1] * p + c[2] * q + c[3] * p * q + c[4] * q * q;
  }
  return std::clamp(out, -limit_, limit_);
}

FloatController::FloatController(ControllerSystem system, std::optional<InverseTable> inverse)
    : system_(std::move(system)), inverse_(std::move(inverse)) {
  x_ = Eigen::VectorXd::Zero(system_.A.rows());
  y_ = Eigen::VectorXd::Zero(system_.C.rows());
  u_ = Eigen::VectorXd::Zero(system_.B.cols());
  compensation_ = system_.compensated() && inverse_.has_value();
}

FloatController FloatController::load(const std::string& model_dir, const std::string& variant,
                                      InverseMethod method) {
  return load_files(model_dir + "/controller.json", model_dir + "/actuator.json", variant, method);
}

FloatController FloatController::load_files(const std::string& controller_json, const std::string& actuator_json,
                                            const std::string& variant, InverseMethod method) {
  ControllerSystem s = model::ControllerFile::read(controller_json).system(variant);
  std::optional<InverseTable> inverse;
  if (s.compensated()) inverse = InverseTable::load(actuator_json, method);
  return FloatController(std::move(s), std::move(inverse));
}

void FloatController::set_compensation(bool on) {
  if (on && !(system_.compensated() && inverse_))
    throw std::logic_error("FloatController: " + system_.variant +
                           " has no force-reference outputs (or no inverse table): the compensation cannot be on");
  compensation_ = on;
}

void FloatController::set_state(const Eigen::VectorXd& x) {
  if (x.size() != x_.size())
    throw std::invalid_argument("FloatController::set_state: " + std::to_string(x.size()) + " values for " +
                                std::to_string(x_.size()) + " states");
  x_ = x;
}

Eigen::Vector4d FloatController::step(const Eigen::Vector4d& x_m, const Eigen::Vector4d& x_ref) {
  u_.head<4>() = x_m;
  u_.tail<4>() = x_ref;
  y_.noalias() = system_.C * x_ + system_.D * u_;
  x_ = system_.A * x_ + system_.B * u_;
  Eigen::Vector4d i_c = y_.head<4>();
  if (compensation_)
    for (int j = 0; j < kAxes; ++j) i_c[j] = inverse_->current(y_[j], y_[kAxes + j]);
  return i_c;
}

}  // namespace amb::controller
