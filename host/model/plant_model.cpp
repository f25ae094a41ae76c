#include "model/plant_model.h"

#include <cmath>

#include "model/json_file.h"

namespace amb::model {
namespace {

using plant::ForceFieldTable;
using plant::PlantModel;
using plant::PlantOptions;
using plant::Unbalance;
using plant::kAxes;
using plant::kStations;

constexpr double kPi = 3.14159265358979323846;

void read_plant(const JsonFile& r, PlantModel& m) {
  const Json& j = r.root();
  m.ts_s = r.positive(j, "", "ts_s");
  m.clock_hz = r.positive(j, "", "clock_hz");
  m.speed_rpm = r.nonnegative(j, "", "speed_rpm");

  const Json& bases = r.child(j, "", "bases");
  m.position_base_m = r.positive(bases, "bases", "position_m");
  m.current_base_a = r.positive(bases, "bases", "current_a");
  m.force_base_n = r.positive(bases, "bases", "force_n");

  const Json& stations = r.child(j, "", "stations");
  for (const char* name : kStations) {
    m.stations[name] = static_cast<int>(r.integer(stations, "stations", name, 1, 100000));
  }

  const Json& modal = r.child(j, "", "modal");
  const Json& planes = r.array(r.child(modal, "modal", "plane"), "modal.plane", -1);
  m.n_modes = static_cast<int>(planes.size());
  if (m.n_modes < 1) r.fail("modal.plane", "must list at least one mode");
  const long nm = m.n_modes;
  const Json& kinds = r.array(r.child(modal, "modal", "kind"), "modal.kind", nm);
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

  const Json& shapes = r.child(modal, "modal", "shapes");
  for (const char* name : kStations) {
    const std::string where = std::string("modal.shapes.") + name;
    const Json& st = r.child(shapes, "modal.shapes", name);
    Eigen::Matrix<double, 2, Eigen::Dynamic> rows(2, nm);
    rows.row(0) = r.vector(r.child(st, where, "x"), where + ".x", nm).transpose();
    rows.row(1) = r.vector(r.child(st, where, "y"), where + ".y", nm).transpose();
    m.shapes[name] = rows;
  }
  m.bearing_shapes.resize(kAxes, nm);
  m.sensor_shapes.resize(kAxes, nm);
  m.bearing_shapes << m.shapes["bearing_a"], m.shapes["bearing_b"];
  m.sensor_shapes << m.shapes["sensor_a"], m.shapes["sensor_b"];

  const Json& act = r.child(j, "", "actuator");
  m.current_stiffness = r.positive(act, "actuator", "current_stiffness");
  m.position_stiffness = r.number(act, "actuator", "position_stiffness");
  m.bias_current_a = r.positive(act, "actuator", "bias_current_a");
  const Json& loop = r.child(act, "actuator", "current_loop");
  m.loop_a = r.matrix(r.child(loop, "actuator.current_loop", "A"), "actuator.current_loop.A", -1, -1);
  const long nl = m.loop_a.rows();
  if (m.loop_a.cols() != nl) r.fail("actuator.current_loop.A", "must be square");
  m.loop_b = r.matrix(r.child(loop, "actuator.current_loop", "B"), "actuator.current_loop.B", nl, 1);
  m.loop_c = r.matrix(r.child(loop, "actuator.current_loop", "C"), "actuator.current_loop.C", 1, nl);
  m.loop_d = r.matrix(r.child(loop, "actuator.current_loop", "D"), "actuator.current_loop.D", 1, 1);

  const Json& filter = r.child(j, "", "sensor_filter");
  m.filter_order = static_cast<int>(r.integer(filter, "sensor_filter", "order", 1, 8));
  m.filter_cutoff_hz = r.positive(filter, "sensor_filter", "cutoff_hz");

  const double clocks = m.ts_s * m.clock_hz;
  if (std::abs(clocks - std::round(clocks)) > 1e-6) r.fail("ts_s", "is not a whole number of clocks of clock_hz");
}

void read_force_field(const JsonFile& r, PlantModel& m) {
  const Json& j = r.root();
  ForceFieldTable& f = m.force_field;
  const Json& cur = r.child(j, "", "current_a");
  f.current_start_a = r.number(cur, "current_a", "start");
  f.current_step_a = r.positive(cur, "current_a", "step");
  f.current_count = static_cast<int>(r.integer(cur, "current_a", "count", 4, 100000));
  const Json& pos = r.child(j, "", "position_m");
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
  const Json& bases = r.child(j, "", "bases");
  const double x0 = r.positive(bases, "bases", "position_m");
  const double i_max = r.positive(bases, "bases", "current_a");
  if (std::abs(x0 - m.position_base_m) > 1e-12 * x0 || std::abs(i_max - m.current_base_a) > 1e-12 * i_max)
    r.fail("bases", "position/current bases differ from " + m.plant_file + " (the two files are from different builds)");
  const double far_position = std::max(std::abs(f.position_start_m),
                                       std::abs(f.position_start_m + (f.position_count - 1) * f.position_step_m));
  if (far_position >= m.air_gap_m) r.fail("position_m", "the grid reaches beyond the air gap");
}

void read_bench(const JsonFile& r, PlantModel& m) {
  const Json& j = r.root();
  PlantOptions& o = m.defaults;
  const Json& integ = r.child(j, "", "integration");
  o.step_clocks = static_cast<int>(r.integer(integ, "integration", "step_clocks", 1, 100000));
  const std::string method = r.string(r.child(integ, "integration", "method"), "integration.method");
  if (!plant::parse_step_method(method, &o.step_method))
    r.fail("integration.method", "\"" + method + "\" is not a method (rk4 or transition)");
  const Json& noise = r.child(j, "", "noise");
  o.seed = static_cast<uint64_t>(r.integer(noise, "noise", "seed", 0, INT64_MAX));
  o.process_force_std_n = r.nonnegative(noise, "noise", "process_force_std_pu") * m.force_base_n;
  o.measurement_std_m = r.nonnegative(noise, "noise", "measurement_std_m");
  const Json& adc = r.child(j, "", "adc");
  o.adc_bits = static_cast<int>(r.integer(adc, "adc", "bits", 2, 24));
  o.adc_range_pu = r.positive(adc, "adc", "range_pu");
  const Json& dac = r.child(j, "", "dac");
  o.dac_bits = static_cast<int>(r.integer(dac, "dac", "bits", 2, 24));
  o.dac_range_pu = r.positive(dac, "dac", "range_pu");
  const Json& loop = r.child(j, "", "current_loop");
  o.modulation_delay = r.boolean(loop, "current_loop", "modulation_delay");
  const Json& touch = r.child(j, "", "touchdown");
  o.touchdown = r.boolean(touch, "touchdown", "enabled");
  o.touchdown_clearance_m = r.positive(touch, "touchdown", "clearance_m");
  o.touchdown_stiffness_n_per_m = r.positive(touch, "touchdown", "stiffness_n_per_m");
  o.touchdown_damping_n_s_per_m = r.nonnegative(touch, "touchdown", "damping_n_s_per_m");
  const Json& grav = r.child(j, "", "gravity");
  o.gravity = r.boolean(grav, "gravity", "enabled");
  o.gravity_m_s2 = r.nonnegative(grav, "gravity", "acceleration_m_s2");
  const Json& unb = r.array(r.child(j, "", "unbalance"), "unbalance", -1);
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
  read_plant(JsonFile(plant_json, kRegenerate), m);
  read_force_field(JsonFile(force_field_json, kRegenerate), m);
  read_bench(JsonFile(bench_plant_json, "fix config/bench_plant.toml and regenerate: cmake --build build --target model"),
             m);
  return m;
}

PlantModel load_plant_model(const std::filesystem::path& model_dir) {
  return load_plant_model(model_dir / "plant.json", model_dir / "force_field.json", model_dir / "bench_plant.json");
}

}  // namespace amb::model
