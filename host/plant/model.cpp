#include "plant/model.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace amb::plant {
namespace {

using nlohmann::json;

constexpr double kPi = 3.14159265358979323846;
const char* const kRegenerate = "regenerate it: cmake --build build --target model";

// Python's json module writes NaN and +-Infinity as bare tokens, which are not JSON. Turn them
// into strings before parsing, so that the typed readers below can name the key that holds one.
std::string quote_non_finite(const std::string& text) {
  std::string out;
  out.reserve(text.size() + 64);
  bool in_string = false;
  for (size_t n = 0; n < text.size(); ++n) {
    const char c = text[n];
    if (in_string) {
      out += c;
      if (c == '\\' && n + 1 < text.size()) {
        out += text[++n];
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
      out += c;
      continue;
    }
    bool replaced = false;
    if (c != 'N' && c != 'I' && c != '-') {
      out += c;
      continue;
    }
    for (const char* token : {"NaN", "-Infinity", "Infinity"}) {
      const size_t len = std::char_traits<char>::length(token);
      if (text.compare(n, len, token) == 0) {
        out += '"';
        out += token;
        out += '"';
        n += len - 1;
        replaced = true;
        break;
      }
    }
    if (!replaced) out += c;
  }
  return out;
}

// One JSON file with error messages that name it and the key.
class Reader {
 public:
  Reader(const std::filesystem::path& path, std::string fix) : file_(path.string()), fix_(std::move(fix)) {
    std::ifstream in(path, std::ios::binary);
    if (!in) fail("<file>", "cannot be read (file missing?)");
    std::stringstream buffer;
    buffer << in.rdbuf();
    try {
      root_ = json::parse(quote_non_finite(buffer.str()));
    } catch (const json::exception& err) {  // parse_error, and out_of_range for a number like 1e999
      std::string what = err.what();
      for (char& ch : what) {
        if (ch == '\n' || ch == '\r') ch = ' ';
      }
      fail("<syntax>", "not valid JSON: " + what);
    }
    if (!root_.is_object()) fail("<root>", "must be a JSON object");
  }

  [[noreturn]] void fail(const std::string& key, const std::string& problem) const {
    throw ModelError(file_ + ": " + key + ": " + problem + " (" + fix_ + ")");
  }

  const json& root() const { return root_; }
  const std::string& file() const { return file_; }

  static std::string join(const std::string& where, const std::string& key) {
    return where.empty() ? key : where + "." + key;
  }

  const json& child(const json& obj, const std::string& where, const std::string& key) const {
    if (!obj.is_object()) fail(where, "must be an object");
    const auto it = obj.find(key);
    if (it == obj.end()) fail(join(where, key), "missing key");
    return *it;
  }

  double number(const json& v, const std::string& where) const {
    if (v.is_string()) {
      const auto s = v.get<std::string>();
      if (s == "NaN") fail(where, "is NaN (not a finite number)");
      if (s == "Infinity" || s == "-Infinity") fail(where, "is " + s + " (not a finite number)");
    }
    if (!v.is_number()) fail(where, std::string("must be a number, got ") + v.type_name());
    const double x = v.get<double>();
    if (!std::isfinite(x)) fail(where, "is not a finite number");
    return x;
  }

  double number(const json& obj, const std::string& where, const std::string& key) const {
    return number(child(obj, where, key), join(where, key));
  }

  double positive(const json& obj, const std::string& where, const std::string& key) const {
    const double x = number(obj, where, key);
    if (!(x > 0.0)) fail(join(where, key), "must be positive, got " + format(x));
    return x;
  }

  double nonnegative(const json& obj, const std::string& where, const std::string& key) const {
    const double x = number(obj, where, key);
    if (x < 0.0) fail(join(where, key), "must not be negative, got " + format(x));
    return x;
  }

  int64_t integer(const json& obj, const std::string& where, const std::string& key, int64_t lo, int64_t hi) const {
    const json& v = child(obj, where, key);
    const std::string at = join(where, key);
    if (!v.is_number_integer()) fail(at, std::string("must be an integer, got ") + v.type_name());
    const int64_t n = v.get<int64_t>();
    if (n < lo || n > hi) fail(at, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                                       std::to_string(n));
    return n;
  }

  bool boolean(const json& obj, const std::string& where, const std::string& key) const {
    const json& v = child(obj, where, key);
    if (!v.is_boolean()) fail(join(where, key), std::string("must be true or false, got ") + v.type_name());
    return v.get<bool>();
  }

  std::string string(const json& v, const std::string& where) const {
    if (!v.is_string()) fail(where, std::string("must be a string, got ") + v.type_name());
    return v.get<std::string>();
  }

  const json& array(const json& v, const std::string& where, long size) const {
    if (!v.is_array()) fail(where, std::string("must be an array, got ") + v.type_name());
    if (size >= 0 && static_cast<long>(v.size()) != size)
      fail(where, "has " + std::to_string(v.size()) + " entries, expected " + std::to_string(size));
    return v;
  }

  Eigen::VectorXd vector(const json& v, const std::string& where, long size) const {
    array(v, where, size);
    Eigen::VectorXd out(static_cast<Eigen::Index>(v.size()));
    for (size_t n = 0; n < v.size(); ++n) out(static_cast<Eigen::Index>(n)) = number(v[n], where + "[" + std::to_string(n) + "]");
    return out;
  }

  // A matrix as a list of rows; rows/cols < 0 accept any size (but all rows the same length).
  Eigen::MatrixXd matrix(const json& v, const std::string& where, long rows, long cols) const {
    array(v, where, rows);
    if (v.empty()) fail(where, "must not be empty");
    const json& first = v[0];
    if (!first.is_array()) fail(where + "[0]", std::string("must be a row (array), got ") + first.type_name());
    const long width = cols >= 0 ? cols : static_cast<long>(first.size());
    // every row's length before the allocation: sizes from a damaged file could ask for 80 GB
    for (size_t r = 0; r < v.size(); ++r) array(v[r], where + "[" + std::to_string(r) + "]", width);
    Eigen::MatrixXd out(static_cast<Eigen::Index>(v.size()), width);
    for (size_t r = 0; r < v.size(); ++r) {
      const std::string row_at = where + "[" + std::to_string(r) + "]";
      for (long c = 0; c < width; ++c)
        out(static_cast<Eigen::Index>(r), c) = number(v[r][static_cast<size_t>(c)], row_at + "[" + std::to_string(c) + "]");
    }
    return out;
  }

  static std::string format(double x) {
    std::ostringstream s;
    s << x;
    return s.str();
  }

 private:
  std::string file_;
  std::string fix_;
  json root_;
};

void read_plant(const Reader& r, PlantModel& m) {
  const json& j = r.root();
  m.ts_s = r.positive(j, "", "ts_s");
  m.clock_hz = r.positive(j, "", "clock_hz");
  m.speed_rpm = r.nonnegative(j, "", "speed_rpm");

  const json& bases = r.child(j, "", "bases");
  m.position_base_m = r.positive(bases, "bases", "position_m");
  m.current_base_a = r.positive(bases, "bases", "current_a");
  m.force_base_n = r.positive(bases, "bases", "force_n");

  const json& stations = r.child(j, "", "stations");
  for (const char* name : kStations) {
    m.stations[name] = static_cast<int>(r.integer(stations, "stations", name, 1, 100000));
  }

  const json& modal = r.child(j, "", "modal");
  const json& planes = r.array(r.child(modal, "modal", "plane"), "modal.plane", -1);
  m.n_modes = static_cast<int>(planes.size());
  if (m.n_modes < 1) r.fail("modal.plane", "must list at least one mode");
  const long nm = m.n_modes;
  const json& kinds = r.array(r.child(modal, "modal", "kind"), "modal.kind", nm);
  for (long k = 0; k < nm; ++k) {
    const std::string at = "[" + std::to_string(k) + "]";
    const std::string plane = r.string(planes[static_cast<size_t>(k)], "modal.plane" + at);
    if (plane != "x" && plane != "y") r.fail("modal.plane" + at, "must be \"x\" or \"y\", got \"" + plane + "\"");
    const std::string kind = r.string(kinds[static_cast<size_t>(k)], "modal.kind" + at);
    if (kind != "rigid" && kind != "flexible")
      r.fail("modal.kind" + at, "must be \"rigid\" or \"flexible\", got \"" + kind + "\"");
    m.mode_plane.push_back(plane);
    m.mode_kind.push_back(kind);
  }
  m.frequency_hz = r.vector(r.child(modal, "modal", "frequency_hz"), "modal.frequency_hz", nm);
  m.damping_ratio = r.vector(r.child(modal, "modal", "damping_ratio"), "modal.damping_ratio", nm);
  m.mass = r.matrix(r.child(modal, "modal", "mass"), "modal.mass", nm, nm);
  m.damping = r.matrix(r.child(modal, "modal", "damping"), "modal.damping", nm, nm);
  m.gyroscopic = r.matrix(r.child(modal, "modal", "gyroscopic"), "modal.gyroscopic", nm, nm);
  m.stiffness = r.matrix(r.child(modal, "modal", "stiffness"), "modal.stiffness", nm, nm);
  Eigen::LDLT<Eigen::MatrixXd> mass_ldlt(m.mass);
  if (mass_ldlt.info() != Eigen::Success || !mass_ldlt.isPositive() || mass_ldlt.vectorD().minCoeff() <= 0.0)
    r.fail("modal.mass", "must be symmetric positive definite");

  const json& shapes = r.child(modal, "modal", "shapes");
  for (const char* name : kStations) {
    const std::string where = std::string("modal.shapes.") + name;
    const json& st = r.child(shapes, "modal.shapes", name);
    Eigen::Matrix<double, 2, Eigen::Dynamic> rows(2, nm);
    rows.row(0) = r.vector(r.child(st, where, "x"), where + ".x", nm).transpose();
    rows.row(1) = r.vector(r.child(st, where, "y"), where + ".y", nm).transpose();
    m.shapes[name] = rows;
  }
  m.bearing_shapes.resize(kAxes, nm);
  m.sensor_shapes.resize(kAxes, nm);
  m.bearing_shapes << m.shapes["bearing_a"], m.shapes["bearing_b"];
  m.sensor_shapes << m.shapes["sensor_a"], m.shapes["sensor_b"];

  const json& act = r.child(j, "", "actuator");
  m.current_stiffness = r.positive(act, "actuator", "current_stiffness");
  m.position_stiffness = r.number(act, "actuator", "position_stiffness");
  m.bias_current_a = r.positive(act, "actuator", "bias_current_a");
  const json& loop = r.child(act, "actuator", "current_loop");
  m.loop_a = r.matrix(r.child(loop, "actuator.current_loop", "A"), "actuator.current_loop.A", -1, -1);
  const long nl = m.loop_a.rows();
  if (m.loop_a.cols() != nl) r.fail("actuator.current_loop.A", "must be square");
  m.loop_b = r.matrix(r.child(loop, "actuator.current_loop", "B"), "actuator.current_loop.B", nl, 1);
  m.loop_c = r.matrix(r.child(loop, "actuator.current_loop", "C"), "actuator.current_loop.C", 1, nl);
  m.loop_d = r.matrix(r.child(loop, "actuator.current_loop", "D"), "actuator.current_loop.D", 1, 1);

  const json& filter = r.child(j, "", "sensor_filter");
  m.filter_order = static_cast<int>(r.integer(filter, "sensor_filter", "order", 1, 8));
  m.filter_cutoff_hz = r.positive(filter, "sensor_filter", "cutoff_hz");

  const double clocks = m.ts_s * m.clock_hz;
  if (std::abs(clocks - std::round(clocks)) > 1e-6) r.fail("ts_s", "is not a whole number of clocks of clock_hz");
}

void read_force_field(const Reader& r, PlantModel& m) {
  const json& j = r.root();
  ForceFieldTable& f = m.force_field;
  const json& cur = r.child(j, "", "current_a");
  f.current_start_a = r.number(cur, "current_a", "start");
  f.current_step_a = r.positive(cur, "current_a", "step");
  f.current_count = static_cast<int>(r.integer(cur, "current_a", "count", 4, 100000));
  const json& pos = r.child(j, "", "position_m");
  f.position_start_m = r.number(pos, "position_m", "start");
  f.position_step_m = r.positive(pos, "position_m", "step");
  f.position_count = static_cast<int>(r.integer(pos, "position_m", "count", 4, 100000));
  const Eigen::MatrixXd force = r.matrix(r.child(j, "", "force_n"), "force_n", f.current_count, f.position_count);
  f.force_n.resize(static_cast<size_t>(f.current_count) * static_cast<size_t>(f.position_count));
  for (int i = 0; i < f.current_count; ++i)
    for (int k = 0; k < f.position_count; ++k)
      f.force_n[static_cast<size_t>(i) * static_cast<size_t>(f.position_count) + static_cast<size_t>(k)] = force(i, k);

  m.modulation_delay_s = r.nonnegative(j, "", "modulation_delay_s");
  m.air_gap_m = r.positive(j, "", "air_gap_m");
  const json& bases = r.child(j, "", "bases");
  const double x0 = r.positive(bases, "bases", "position_m");
  const double i_max = r.positive(bases, "bases", "current_a");
  if (std::abs(x0 - m.position_base_m) > 1e-12 * x0 || std::abs(i_max - m.current_base_a) > 1e-12 * i_max)
    r.fail("bases", "position/current bases differ from " + m.plant_file + " (the two files are from different builds)");
  const double far_position = std::max(std::abs(f.position_start_m),
                                       std::abs(f.position_start_m + (f.position_count - 1) * f.position_step_m));
  if (far_position >= m.air_gap_m) r.fail("position_m", "the grid reaches beyond the air gap");
}

void read_bench(const Reader& r, PlantModel& m) {
  const json& j = r.root();
  PlantOptions& o = m.defaults;
  const json& integ = r.child(j, "", "integration");
  o.step_clocks = static_cast<int>(r.integer(integ, "integration", "step_clocks", 1, 100000));
  const std::string method = r.string(r.child(integ, "integration", "method"), "integration.method");
  if (!parse_step_method(method, &o.step_method))
    r.fail("integration.method", "\"" + method + "\" is not a method (rk4 or transition)");
  const json& noise = r.child(j, "", "noise");
  o.seed = static_cast<uint64_t>(r.integer(noise, "noise", "seed", 0, INT64_MAX));
  o.process_force_std_n = r.nonnegative(noise, "noise", "process_force_std_pu") * m.force_base_n;
  o.measurement_std_m = r.nonnegative(noise, "noise", "measurement_std_m");
  const json& adc = r.child(j, "", "adc");
  o.adc_bits = static_cast<int>(r.integer(adc, "adc", "bits", 2, 24));
  o.adc_range_pu = r.positive(adc, "adc", "range_pu");
  const json& dac = r.child(j, "", "dac");
  o.dac_bits = static_cast<int>(r.integer(dac, "dac", "bits", 2, 24));
  o.dac_range_pu = r.positive(dac, "dac", "range_pu");
  const json& loop = r.child(j, "", "current_loop");
  o.modulation_delay = r.boolean(loop, "current_loop", "modulation_delay");
  const json& touch = r.child(j, "", "touchdown");
  o.touchdown = r.boolean(touch, "touchdown", "enabled");
  o.touchdown_clearance_m = r.positive(touch, "touchdown", "clearance_m");
  o.touchdown_stiffness_n_per_m = r.positive(touch, "touchdown", "stiffness_n_per_m");
  o.touchdown_damping_n_s_per_m = r.nonnegative(touch, "touchdown", "damping_n_s_per_m");
  const json& grav = r.child(j, "", "gravity");
  o.gravity = r.boolean(grav, "gravity", "enabled");
  o.gravity_m_s2 = r.nonnegative(grav, "gravity", "acceleration_m_s2");
  const json& unb = r.array(r.child(j, "", "unbalance"), "unbalance", -1);
  for (size_t n = 0; n < unb.size(); ++n) {
    const std::string where = "unbalance[" + std::to_string(n) + "]";
    Unbalance u;
    u.station = r.string(r.child(unb[n], where, "station"), where + ".station");
    if (m.shapes.find(u.station) == m.shapes.end()) r.fail(where + ".station", "unknown station \"" + u.station + "\"");
    u.mass_eccentricity_kg_m = r.nonnegative(unb[n], where, "mass_eccentricity_kg_m");
    u.phase_rad = r.number(unb[n], where, "phase_deg") * kPi / 180.0;
    o.unbalance.push_back(u);
  }
  o.speed_rpm = m.speed_rpm;
}

}  // namespace

PlantModel load_plant_model(const std::filesystem::path& plant_json, const std::filesystem::path& force_field_json,
                            const std::filesystem::path& bench_plant_json) {
  PlantModel m;
  m.plant_file = plant_json.string();
  m.force_field_file = force_field_json.string();
  m.bench_file = bench_plant_json.string();
  read_plant(Reader(plant_json, kRegenerate), m);
  read_force_field(Reader(force_field_json, kRegenerate), m);
  read_bench(Reader(bench_plant_json, "fix config/bench_plant.toml and regenerate: cmake --build build --target model"),
             m);
  return m;
}

PlantModel load_plant_model(const std::filesystem::path& model_dir) {
  return load_plant_model(model_dir / "plant.json", model_dir / "force_field.json", model_dir / "bench_plant.json");
}

}  // namespace amb::plant
