#include "controller/float_controller.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

namespace amb::controller {

namespace {

using nlohmann::json;

json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "<file>", "cannot open (run python -m gen build, or cmake --build build --target model)");
  try {
    return json::parse(in);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number like 1e999
    std::string what = e.what();
    for (char& ch : what)
      if (ch == '\n' || ch == '\r') ch = ' ';
    throw ConfigError(path, "<syntax>", "not valid JSON: " + what);
  }
}

const json& member(const json& j, const std::string& key, const std::string& path, const std::string& where) {
  if (!j.is_object() || !j.contains(key))
    throw ConfigError(path, where.empty() ? key : where + "." + key, "missing (regenerate with python -m gen build)");
  return j.at(key);
}

std::string dotted(const std::string& where, const std::string& key) { return where.empty() ? key : where + "." + key; }

std::vector<std::string> names(const json& j, const std::string& key, const std::string& path, const std::string& where) {
  const json& v = member(j, key, path, where);
  if (!v.is_array()) throw ConfigError(path, dotted(where, key), "must be a list of names");
  std::vector<std::string> out;
  for (const json& s : v) {
    if (!s.is_string()) throw ConfigError(path, dotted(where, key), "must be a list of names");
    out.push_back(s.get<std::string>());
  }
  return out;
}

std::vector<double> numbers(const json& j, const std::string& key, const std::string& path, const std::string& where) {
  const json& v = member(j, key, path, where);
  if (!v.is_array()) throw ConfigError(path, dotted(where, key), "must be a list of numbers");
  std::vector<double> out;
  for (const json& x : v) {
    if (!x.is_number()) throw ConfigError(path, dotted(where, key), "must be a list of numbers");
    out.push_back(x.get<double>());
  }
  return out;
}

double number(const json& j, const std::string& key, const std::string& path, const std::string& where) {
  const json& v = member(j, key, path, where);
  if (!v.is_number()) throw ConfigError(path, dotted(where, key), "must be a number");
  return v.get<double>();
}

Eigen::MatrixXd matrix(const json& j, const std::string& key, Eigen::Index rows, Eigen::Index cols,
                       const std::string& path, const std::string& where) {
  const json& v = member(j, key, path, where);
  const std::string field = dotted(where, key);
  if (!v.is_array() || static_cast<Eigen::Index>(v.size()) != rows)
    throw ConfigError(path, field, "must be a list of " + std::to_string(rows) + " rows");
  // every row's length before the allocation: sizes from a damaged file could ask for 80 GB
  for (Eigen::Index r = 0; r < rows; ++r)
    if (!v[r].is_array() || static_cast<Eigen::Index>(v[r].size()) != cols)
      throw ConfigError(path, field, "row " + std::to_string(r) + " must have " + std::to_string(cols) + " numbers");
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index r = 0; r < rows; ++r) {
    const json& row = v[r];
    for (Eigen::Index c = 0; c < cols; ++c) {
      if (!row[c].is_number()) throw ConfigError(path, field, "entries must be numbers");
      m(r, c) = row[c].get<double>();
      if (!std::isfinite(m(r, c))) throw ConfigError(path, field, "entries must be finite");
    }
  }
  return m;
}

bool starts_with(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }

// Cell index in [0, cells-1] and the local coordinate in [0, 1] on a uniform grid (gen's _locate).
std::pair<int, double> locate(const std::vector<double>& grid, double value) {
  const int cells = static_cast<int>(grid.size()) - 1;
  const double scaled = (value - grid.front()) / (grid.back() - grid.front()) * cells;
  const int index = std::clamp(static_cast<int>(std::floor(scaled)), 0, cells - 1);
  return {index, std::clamp(scaled - index, 0.0, 1.0)};
}

}  // namespace

bool ControllerSystem::compensated() const {
  if (outputs.size() != 8) return false;
  for (int j = 0; j < 4; ++j)
    if (!starts_with(outputs[j], "F_r") || !starts_with(outputs[4 + j], "x_b")) return false;
  return true;
}

std::vector<std::string> variant_names(const std::string& path) {
  const json j = read_json(path);
  if (!j.is_object()) throw ConfigError(path, "<root>", "must be an object of controller variants");
  std::vector<std::string> out;
  if (j.contains("variants") && !j.at("variants").is_array())
    throw ConfigError(path, "variants", "must be a list of variant names (run python -m gen build)");
  if (j.contains("variants")) {   // gen control's list, in order
    for (const json& v : j.at("variants")) {
      if (!v.is_string() || !j.contains(v.get<std::string>()))
        throw ConfigError(path, "variants", "names a variant that is missing (run python -m gen build)");
      if (std::find(out.begin(), out.end(), v.get<std::string>()) != out.end())
        throw ConfigError(path, "variants", "names " + v.get<std::string>() + " twice (run python -m gen build)");
      out.push_back(v.get<std::string>());
    }
    return out;
  }
  for (auto it = j.begin(); it != j.end(); ++it)
    if (it->is_object() && it->contains("A") && it->contains("B") && it->contains("C") && it->contains("D"))
      out.push_back(it.key());
  return out;
}

ControllerSystem load_system(const std::string& path, const std::string& variant) {
  const json j = read_json(path);
  const json& v = member(j, variant, path, "");
  ControllerSystem s;
  s.variant = variant;
  s.states = names(v, "states", path, variant);
  s.inputs = names(v, "inputs", path, variant);
  s.outputs = names(v, "outputs", path, variant);
  const auto n = static_cast<Eigen::Index>(s.states.size());
  const auto m = static_cast<Eigen::Index>(s.inputs.size());
  const auto p = static_cast<Eigen::Index>(s.outputs.size());
  s.A = matrix(v, "A", n, n, path, variant);
  s.B = matrix(v, "B", n, m, path, variant);
  s.C = matrix(v, "C", p, n, path, variant);
  s.D = matrix(v, "D", p, m, path, variant);
  s.ts_s = number(v, "ts_s", path, variant);
  if (!(s.ts_s > 0)) throw ConfigError(path, variant + ".ts_s", "must be a positive sample time in s");
  bool inputs_ok = m == 8;
  for (int k = 0; inputs_ok && k < 4; ++k)
    inputs_ok = starts_with(s.inputs[k], "x_m") && starts_with(s.inputs[4 + k], "x_ref");
  if (!inputs_ok)
    throw ConfigError(path, variant + ".inputs", "must be x_m (4) then x_ref (4), as the controller's input registers");
  bool outputs_ok = s.compensated();
  if (!outputs_ok && p == 4) {
    outputs_ok = true;
    for (int k = 0; k < 4; ++k) outputs_ok = outputs_ok && starts_with(s.outputs[k], "i_c");
  }
  if (!outputs_ok) throw ConfigError(path, variant + ".outputs", "must be i_c (4), or F_r (4) then x_b (4)");
  return s;
}

InverseTable InverseTable::load(const std::string& path, InverseMethod method) {
  const json j = read_json(path);
  const json& tables = member(j, "tables", path, "");
  InverseTable t;
  t.method_ = method;
  t.limit_ = number(tables, "output_limit_pu", path, "tables");
  if (method == InverseMethod::kSumOfAreas) {
    const std::string where = "tables.sum_of_areas";
    const json& s = member(tables, "sum_of_areas", path, "tables");
    t.x_ = numbers(s, "x_breaks", path, where);
    t.f_ = numbers(s, "f_breaks", path, where);
    if (t.x_.size() < 2 || t.f_.size() < 2) throw ConfigError(path, where, "needs at least 2 breakpoints an axis");
    const Eigen::MatrixXd cur = matrix(s, "current", static_cast<Eigen::Index>(t.x_.size()),
                                       static_cast<Eigen::Index>(t.f_.size()), path, where);
    const int nx = static_cast<int>(t.x_.size()), nf = static_cast<int>(t.f_.size());
    t.values_.resize(static_cast<std::size_t>(nx) * nf);
    for (int a = 0; a < nx; ++a)
      for (int b = 0; b < nf; ++b) t.values_[static_cast<std::size_t>(a) * nf + b] = cur(a, b);
    const double dx = (t.x_.back() - t.x_.front()) / (nx - 1), df = (t.f_.back() - t.f_.front()) / (nf - 1);
    for (int a = 0; a < nx; ++a)
      for (int b = 0; b + 1 < nf; ++b) t.max_force_slope_ = std::max(t.max_force_slope_, std::abs(cur(a, b + 1) - cur(a, b)) / df);
    for (int a = 0; a + 1 < nx; ++a)
      for (int b = 0; b < nf; ++b) t.max_position_slope_ = std::max(t.max_position_slope_, std::abs(cur(a + 1, b) - cur(a, b)) / dx);
    for (int a = 0; a + 1 < nx; ++a)
      for (int b = 0; b + 1 < nf; ++b)
        t.max_mixed_difference_ = std::max(t.max_mixed_difference_,
                                           std::abs(cur(a, b) - cur(a, b + 1) - cur(a + 1, b) + cur(a + 1, b + 1)));
  } else {
    const std::string where = "tables.quadratic_surface";
    const json& s = member(tables, "quadratic_surface", path, "tables");
    t.x_ = numbers(s, "x_edges", path, where);
    t.f_ = numbers(s, "f_edges", path, where);
    if (t.x_.size() < 2 || t.f_.size() < 2) throw ConfigError(path, where, "needs at least 2 edges an axis");
    const int px = static_cast<int>(t.x_.size()) - 1, pf = static_cast<int>(t.f_.size()) - 1;
    const json& c = member(s, "coeffs", path, where);
    if (!c.is_array() || static_cast<int>(c.size()) != px)
      throw ConfigError(path, where + ".coeffs", "must be pieces_x x pieces_F x 5 numbers");
    t.values_.resize(static_cast<std::size_t>(px) * pf * 5);
    const double dx = (t.x_.back() - t.x_.front()) / px, df = (t.f_.back() - t.f_.front()) / pf;
    for (int a = 0; a < px; ++a) {
      if (!c[a].is_array() || static_cast<int>(c[a].size()) != pf)
        throw ConfigError(path, where + ".coeffs", "must be pieces_x x pieces_F x 5 numbers");
      for (int b = 0; b < pf; ++b) {
        const json& k = c[a][b];
        if (!k.is_array() || k.size() != 5)
          throw ConfigError(path, where + ".coeffs", "must be pieces_x x pieces_F x 5 numbers (c0..c4)");
        double q[5];
        for (int n = 0; n < 5; ++n) {
          if (!k[n].is_number()) throw ConfigError(path, where + ".coeffs", "entries must be numbers");
          q[n] = k[n].get<double>();
          t.values_[(static_cast<std::size_t>(a) * pf + b) * 5 + n] = q[n];
        }
        // di/du = c1 + c3 v, di/dv = c2 + c3 u + 2 c4 v: extremes at the corners of the piece
        for (int corner = 0; corner < 4; ++corner) {
          const double u = corner & 1, v = (corner >> 1) & 1;
          t.max_position_slope_ = std::max(t.max_position_slope_, std::abs(q[1] + q[3] * v) / dx);
          t.max_force_slope_ = std::max(t.max_force_slope_, std::abs(q[2] + q[3] * u + 2 * q[4] * v) / df);
        }
      }
    }
  }
  return t;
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
  ControllerSystem s = load_system(controller_json, variant);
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
