#include "model/controller_model.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "model/json_file.h"

namespace amb::model {

namespace {

const char* const kRegenerateGen = "regenerate with python -m gen build";

// controller.json and actuator.json: a bare NaN / Infinity token is not JSON (<syntax>).
JsonFile read_controller_json(const std::string& path) {
  return JsonFile(path, kRegenerateGen, JsonFile::NonFinite::kSyntaxError, "cannot open",
                  "run python -m gen build, or cmake --build build --target model");
}

const Json& member(const JsonFile& r, const Json& j, const std::string& key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) r.fail(JsonFile::join(where, key), "missing");
  return j.at(key);
}

std::vector<std::string> names(const JsonFile& r, const Json& j, const std::string& key, const std::string& where) {
  const Json& v = member(r, j, key, where);
  if (!v.is_array()) r.fail(JsonFile::join(where, key), "must be a list of names");
  std::vector<std::string> out;
  for (const Json& s : v) {
    if (!s.is_string()) r.fail(JsonFile::join(where, key), "must be a list of names");
    out.push_back(s.get<std::string>());
  }
  return out;
}

std::vector<double> numbers(const JsonFile& r, const Json& j, const std::string& key, const std::string& where) {
  const Json& v = member(r, j, key, where);
  if (!v.is_array()) r.fail(JsonFile::join(where, key), "must be a list of numbers");
  std::vector<double> out;
  for (const Json& x : v) {
    if (!x.is_number()) r.fail(JsonFile::join(where, key), "must be a list of numbers");
    out.push_back(x.get<double>());
  }
  return out;
}

double number(const JsonFile& r, const Json& j, const std::string& key, const std::string& where) {
  const Json& v = member(r, j, key, where);
  if (!v.is_number()) r.fail(JsonFile::join(where, key), "must be a number");
  return v.get<double>();
}

Eigen::MatrixXd matrix(const JsonFile& r, const Json& j, const std::string& key, Eigen::Index rows, Eigen::Index cols,
                       const std::string& where) {
  const Json& v = member(r, j, key, where);
  const std::string field = JsonFile::join(where, key);
  if (!v.is_array() || static_cast<Eigen::Index>(v.size()) != rows)
    r.fail(field, "must be a list of " + std::to_string(rows) + " rows");
  // every row's length before the allocation: sizes from a damaged file could ask for 80 GB
  for (Eigen::Index row = 0; row < rows; ++row)
    if (!v[row].is_array() || static_cast<Eigen::Index>(v[row].size()) != cols)
      r.fail(field, "row " + std::to_string(row) + " must have " + std::to_string(cols) + " numbers");
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index row = 0; row < rows; ++row) {
    const Json& line = v[row];
    for (Eigen::Index c = 0; c < cols; ++c) {
      if (!line[c].is_number()) r.fail(field, "entries must be numbers");
      m(row, c) = line[c].get<double>();
      if (!std::isfinite(m(row, c))) r.fail(field, "entries must be finite");
    }
  }
  return m;
}

bool starts_with(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }

}  // namespace

bool ControllerSystem::compensated() const {
  if (outputs.size() != 8) return false;
  for (int j = 0; j < 4; ++j)
    if (!starts_with(outputs[j], "F_r") || !starts_with(outputs[4 + j], "x_b")) return false;
  return true;
}

ControllerFile ControllerFile::read(const std::string& path) {
  ControllerFile f;
  f.path_ = path;
  f.file_ = std::make_shared<const JsonFile>(read_controller_json(path));
  return f;
}

std::vector<std::string> ControllerFile::variants() const {
  const JsonFile& r = *file_;
  const Json& j = r.root();
  std::vector<std::string> out;
  if (j.contains("variants") && !j.at("variants").is_array())
    r.fail("variants", "must be a list of variant names", kRunGen);
  if (j.contains("variants")) {  // gen control's list, in order
    for (const Json& v : j.at("variants")) {
      if (!v.is_string() || !j.contains(v.get<std::string>()))
        r.fail("variants", "names a variant that is missing", kRunGen);
      if (std::find(out.begin(), out.end(), v.get<std::string>()) != out.end())
        r.fail("variants", "names " + v.get<std::string>() + " twice", kRunGen);
      out.push_back(v.get<std::string>());
    }
    return out;
  }
  for (auto it = j.begin(); it != j.end(); ++it)
    if (it->is_object() && it->contains("A") && it->contains("B") && it->contains("C") && it->contains("D"))
      out.push_back(it.key());
  return out;
}

ControllerSystem ControllerFile::system(const std::string& variant) const {
  const JsonFile& r = *file_;
  const Json& v = member(r, r.root(), variant, "");
  ControllerSystem s;
  s.variant = variant;
  s.states = names(r, v, "states", variant);
  s.inputs = names(r, v, "inputs", variant);
  s.outputs = names(r, v, "outputs", variant);
  const auto n = static_cast<Eigen::Index>(s.states.size());
  const auto m = static_cast<Eigen::Index>(s.inputs.size());
  const auto p = static_cast<Eigen::Index>(s.outputs.size());
  s.A = matrix(r, v, "A", n, n, variant);
  s.B = matrix(r, v, "B", n, m, variant);
  s.C = matrix(r, v, "C", p, n, variant);
  s.D = matrix(r, v, "D", p, m, variant);
  s.ts_s = number(r, v, "ts_s", variant);
  if (!(s.ts_s > 0)) r.fail(variant + ".ts_s", "must be a positive sample time in s");
  bool inputs_ok = m == 8;
  for (int k = 0; inputs_ok && k < 4; ++k)
    inputs_ok = starts_with(s.inputs[k], "x_m") && starts_with(s.inputs[4 + k], "x_ref");
  if (!inputs_ok) r.fail(variant + ".inputs", "must be x_m (4) then x_ref (4), as the controller's input registers");
  bool outputs_ok = s.compensated();
  if (!outputs_ok && p == 4) {
    outputs_ok = true;
    for (int k = 0; k < 4; ++k) outputs_ok = outputs_ok && starts_with(s.outputs[k], "i_c");
  }
  if (!outputs_ok) r.fail(variant + ".outputs", "must be i_c (4), or F_r (4) then x_b (4)");
  return s;
}

std::vector<double> ControllerFile::state_scale(const std::string& variant) const {
  const JsonFile& r = *file_;
  const Json& v = member(r, r.root(), variant, "");
  const Json& bases = member(r, v, "bases", variant);
  if (!bases.is_object() || !bases.contains("state_scale")) return {};
  return numbers(r, bases, "state_scale", variant + ".bases");
}

InverseTableData read_inverse_table(const std::string& path, InverseMethod method) {
  const JsonFile r = read_controller_json(path);
  const Json& tables = member(r, r.root(), "tables", "");
  InverseTableData t;
  t.method = method;
  t.limit_pu = number(r, tables, "output_limit_pu", "tables");
  if (method == InverseMethod::kSumOfAreas) {
    const std::string where = "tables.sum_of_areas";
    const Json& s = member(r, tables, "sum_of_areas", "tables");
    t.x = numbers(r, s, "x_breaks", where);
    t.f = numbers(r, s, "f_breaks", where);
    if (t.x.size() < 2 || t.f.size() < 2) r.fail(where, "needs at least 2 breakpoints an axis");
    t.current = matrix(r, s, "current", static_cast<Eigen::Index>(t.x.size()), static_cast<Eigen::Index>(t.f.size()),
                       where);
  } else {
    const std::string where = "tables.quadratic_surface";
    const Json& s = member(r, tables, "quadratic_surface", "tables");
    t.x = numbers(r, s, "x_edges", where);
    t.f = numbers(r, s, "f_edges", where);
    if (t.x.size() < 2 || t.f.size() < 2) r.fail(where, "needs at least 2 edges an axis");
    const int px = static_cast<int>(t.x.size()) - 1, pf = static_cast<int>(t.f.size()) - 1;
    const Json& c = member(r, s, "coeffs", where);
    if (!c.is_array() || static_cast<int>(c.size()) != px)
      r.fail(where + ".coeffs", "must be pieces_x x pieces_F x 5 numbers");
    t.coeffs.resize(static_cast<std::size_t>(px) * pf * 5);
    for (int a = 0; a < px; ++a) {
      if (!c[a].is_array() || static_cast<int>(c[a].size()) != pf)
        r.fail(where + ".coeffs", "must be pieces_x x pieces_F x 5 numbers");
      for (int b = 0; b < pf; ++b) {
        const Json& k = c[a][b];
        if (!k.is_array() || k.size() != 5) r.fail(where + ".coeffs", "must be pieces_x x pieces_F x 5 numbers (c0..c4)");
        for (int n = 0; n < 5; ++n) {
          if (!k[n].is_number()) r.fail(where + ".coeffs", "entries must be numbers");
          t.coeffs[(static_cast<std::size_t>(a) * pf + b) * 5 + n] = k[n].get<double>();
        }
      }
    }
  }
  return t;
}

std::vector<ScheduledDesign> read_controller_schedule(const std::string& model_dir, const std::string& variant) {
  std::vector<ScheduledDesign> designs;
  const std::string index = model_dir + "/controller_schedule/schedule.json";
  if (!std::filesystem::exists(index)) return designs;
  const JsonFile r(index, kRunGen);
  const Json& list = r.array(r.child(r.root(), "", "designs"), "designs", -1);
  for (size_t n = 0; n < list.size(); ++n) {
    const std::string where = "designs[" + std::to_string(n) + "]";
    const Json& d = list[n];
    const Json& vs = r.array(r.child(d, where, "variants"), where + ".variants", -1);
    bool listed = false;
    for (size_t k = 0; k < vs.size(); ++k)
      listed = listed || r.string(vs[k], where + ".variants[" + std::to_string(k) + "]") == variant;
    if (!listed) continue;
    const std::string dir = r.string(r.child(d, where, "dir"), where + ".dir");
    designs.push_back({r.number(d, where, "speed_rpm"), dir == "." ? model_dir : model_dir + "/" + dir});
  }
  return designs;
}

}  // namespace amb::model
