// Accuracy gates of the plant: linear limit vs the exact ZOH solution of plant.json's continuous
// model, RK4 vs a 20x finer step, and the force field vs the generator's exact force law.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <unsupported/Eigen/MatrixFunctions>
#include <vector>

#include "common.h"

namespace {

using amb::plant::Axes;
using amb::plant::Plant;
using amb::plant::PlantOptions;
using nlohmann::json;

json read_json(const std::filesystem::path& path) {
  std::ifstream in(path);
  return json::parse(in);
}

Eigen::MatrixXd to_matrix(const json& rows) {
  Eigen::MatrixXd m(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(rows[0].size()));
  for (size_t r = 0; r < rows.size(); ++r)
    for (size_t c = 0; c < rows[r].size(); ++c) m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = rows[r][c].get<double>();
  return m;
}

// Linear limit: the plant with F = k_i i_m + k_x x (eq. (2)), no noise, no touchdown, against the
// exact zero-order-hold solution of plant.json's `continuous` model (9)-(11) at the plant's step
// (inputs are held over a step in both), with the modulation delay as whole steps of the input.
// Bound 1e-6 of the largest response: low enough that a second-order integrator fails it (the
// midpoint method in place of RK4 was measured at 8e-6 here, 4e-5 in the test below), so the gate
// checks that the integrator is of fourth order and that inputs, delay and units are right (one
// step of delay off is ~2e-3). The fastest dynamics are the 5 kHz filter (|lambda h| = 0.16) and
// the 2.35 kHz mode (0.074); the response itself is dominated by the rigid modes (lambda h ~ 2e-3).
TEST(AccuracyLinearLimit, SensorResponseMatchesTheZohSolution) {
  const auto& m = amb_test::model();
  PlantOptions o = amb_test::quiet_options();
  o.linear_forces = true;
  o.touchdown = false;
  Plant plant(m, o);
  const json cont = read_json(amb_test::model_dir() / "plant.json")["continuous"];
  const Eigen::MatrixXd a = to_matrix(cont["A"]), b = to_matrix(cont["B"]), c = to_matrix(cont["C"]);
  const Eigen::Index n = a.rows(), nu = b.cols();
  ASSERT_EQ(nu, 6) << "inputs: 4 control currents, 2 disturbance forces";
  Eigen::MatrixXd block = Eigen::MatrixXd::Zero(n + nu, n + nu);
  block.topLeftCorner(n, n) = a * plant.step_s();
  block.topRightCorner(n, nu) = b * plant.step_s();
  const Eigen::MatrixXd phi = block.exp();
  const Eigen::MatrixXd ad = phi.topLeftCorner(n, n), bd = phi.topRightCorner(n, nu);

  const double i_max = m.current_base_a;
  const Axes reference{0.02 * i_max, -0.01 * i_max, 0.0, 0.015 * i_max};  // a small current step
  const double dist_x = 5.0, dist_y = -3.0;                                // and a disturbance (N)
  plant.set_current_reference_a(reference);
  plant.set_disturbance_n(dist_x, dist_y);
  const int delay = static_cast<int>(std::lround(m.modulation_delay_s / plant.step_s()));

  Eigen::VectorXd x = Eigen::VectorXd::Zero(n), u(nu);
  double worst = 0.0, largest = 0.0;
  const int steps = static_cast<int>(std::lround(5e-3 / plant.step_s()));  // 5 ms open loop (unstable: k_x)
  for (int k = 0; k < steps; ++k) {
    for (int a_ = 0; a_ < 4; ++a_) u(a_) = k >= delay ? reference[a_] : 0.0;
    u(4) = dist_x;
    u(5) = dist_y;
    x = ad * x + bd * u;
    plant.step();
    const Eigen::VectorXd y = c * x;
    for (int s = 0; s < 4; ++s) {
      worst = std::max(worst, std::abs(plant.sensor_displacement_m()[s] - y(s)));
      largest = std::max(largest, std::abs(y(s)));
    }
  }
  const double relative = worst / largest;
  std::cout << "    linear limit over 5 ms (" << steps << " steps of " << plant.step_s() * 1e6
            << " us, delay " << delay << " steps): largest sensor response " << largest * 1e6 << " um, max error "
            << worst * 1e12 << " pm = " << relative << " of it; bound 1e-6, margin " << 1e-6 / relative << "x\n";
  EXPECT_GT(largest, 1e-6) << "the test must move the rotor";
  EXPECT_LT(relative, 1e-6);
}

// Integrator error: the full nonlinear plant (force field, delay, unbalance at 6000 rpm, process
// noise, a disturbance step, a PD controller at Ts) at the default step against the same plant at
// a 20x finer step (25 clocks). RK4's global error scales with h^4, so the fine run is 1.6e5 times
// more accurate and the difference is the default step's own error. Bound 1e-6 of the largest
// sensor response, as for the linear limit (a second-order method: 4e-5).
TEST(AccuracyIntegrator, DefaultStepAgainstA20xFinerStep) {
  const auto& m = amb_test::model();
  auto run = [&](int step_clocks) {
    PlantOptions o = m.defaults;
    o.step_clocks = step_clocks;
    o.measurement_std_m = 0.0;  // only the sensor read-out is compared; the ADC noise is drawn per step
    o.speed_rpm = 6000.0;
    Plant plant(m, o);
    amb_test::PdController pd(m);
    const int per_sample = static_cast<int>(std::lround(m.ts_s / plant.step_s()));
    std::vector<Axes> out;
    const int samples = static_cast<int>(std::lround(20e-3 / m.ts_s));
    for (int n = 0; n < samples; ++n) {
      if (n == samples / 4) plant.set_disturbance_n(0.2 * m.force_base_n, 0.0);
      plant.set_current_reference_a(pd.update(plant.sensor_displacement_m()));
      for (int k = 0; k < per_sample; ++k) plant.step();
      out.push_back(plant.sensor_displacement_m());
    }
    EXPECT_FALSE(plant.touchdown().any());
    return out;
  };
  const int coarse_clocks = m.defaults.step_clocks, fine_clocks = coarse_clocks / 20;
  ASSERT_EQ(fine_clocks * 20, coarse_clocks);
  const auto coarse = run(coarse_clocks), fine = run(fine_clocks);
  double worst = 0.0, largest = 0.0;
  for (size_t k = 0; k < fine.size(); ++k)
    for (int s = 0; s < 4; ++s) {
      worst = std::max(worst, std::abs(coarse[k][s] - fine[k][s]));
      largest = std::max(largest, std::abs(fine[k][s]));
    }
  const double relative = worst / largest;
  std::cout << "    RK4 step " << coarse_clocks << " vs " << fine_clocks << " clocks over 20 ms (closed loop, "
            << "nonlinear): largest response " << largest * 1e6 << " um, max difference " << worst * 1e12
            << " pm = " << relative << " of it; bound 1e-6, margin " << 1e-6 / relative << "x\n";
  EXPECT_GT(largest, 1e-6);
  EXPECT_LT(relative, 1e-6);
}

// The plant's bicubic force field against the generator's exact force law (gen.actuator, through
// force_field_vectors.json) at seeded points off the grid. The plant must be far more accurate
// than the controller's interpolators it will test: bound = 1/10 of the paper's implementation
// error of the sum-of-areas interpolator (Table III: rms 0.71 N, max 4.12 N).
TEST(AccuracyForceField, InterpolationAgainstTheGeneratorVectors) {
  const auto& m = amb_test::model();
  const amb::plant::ForceField field(m.force_field);
  const json v = read_json(amb_test::model_dir() / "force_field_vectors.json");
  const auto& cur = v["current_a"];
  const auto& pos = v["position_m"];
  const auto& frc = v["force_n"];
  const auto& op = v["operating"];
  ASSERT_EQ(cur.size(), frc.size());
  ASSERT_GT(cur.size(), 1000u);
  double sq[2] = {0, 0}, mx[2] = {0, 0};
  long count[2] = {0, 0};
  bool clamped = false;
  for (size_t k = 0; k < cur.size(); ++k) {
    const double err = std::abs(field.force(cur[k].get<double>(), pos[k].get<double>(), &clamped) - frc[k].get<double>());
    for (int set = 0; set < 2; ++set) {
      if (set == 1 && !op[k].get<bool>()) continue;
      sq[set] += err * err;
      mx[set] = std::max(mx[set], err);
      ++count[set];
    }
  }
  EXPECT_FALSE(clamped) << "the vectors lie inside the grid";
  const double rms_all = std::sqrt(sq[0] / count[0]), rms_op = std::sqrt(sq[1] / count[1]);
  const double paper_rms = 0.71, paper_max = 4.12;  // Table III, sum of areas
  std::cout << "    force field, " << m.force_field.current_count << " x " << m.force_field.position_count
            << " grid, bicubic: operating range (" << count[1] << " points) rms/max " << rms_op << " / " << mx[1]
            << " N; whole grid (" << count[0] << " points, out to " << field.position_max_m() / m.air_gap_m
            << " x0) rms/max " << rms_all << " / " << mx[0] << " N; 1 pu = " << m.force_base_n << " N\n";
  std::cout << "    gate: paper (Table III, controller's sum of areas) rms/max " << paper_rms << " / " << paper_max
            << " N; plant bound 1/10 of it " << paper_rms / 10 << " / " << paper_max / 10 << " N; ours " << rms_op
            << " / " << mx[1] << " N; margin " << paper_rms / 10 / rms_op << "x / " << paper_max / 10 / mx[1] << "x\n";
  EXPECT_LT(rms_op, paper_rms / 10);
  EXPECT_LT(mx[1], paper_max / 10);
  // Out to 0.95 x0 the law is steep (saturation at a small gap); the error stays below 0.1 % of 1 pu.
  EXPECT_LT(mx[0], 1e-3 * m.force_base_n);
}

// The field's slopes at the operating point are the linearisation (2) of plant.json.
TEST(AccuracyForceField, SlopesAtTheCentreAreTheLinearisation) {
  const auto& m = amb_test::model();
  const amb::plant::ForceField field(m.force_field);
  const double di = 0.01 * m.current_base_a, dx = 0.01 * m.position_base_m;
  const double k_i = (field.force(di, 0.0) - field.force(-di, 0.0)) / (2 * di);
  const double k_x = (field.force(0.0, dx) - field.force(0.0, -dx)) / (2 * dx);
  std::cout << "    k_i: plant.json " << m.current_stiffness << " N/A, field " << k_i << " N/A ("
            << (k_i / m.current_stiffness - 1) * 100 << " %); k_x: plant.json " << m.position_stiffness
            << " N/m, field " << k_x << " N/m (" << (k_x / m.position_stiffness - 1) * 100 << " %)\n";
  EXPECT_NEAR(k_i / m.current_stiffness, 1.0, 2e-3);
  EXPECT_NEAR(k_x / m.position_stiffness, 1.0, 2e-3);
  EXPECT_NEAR(field.force(m.current_base_a, 0.0), m.force_base_n, 1e-6 * m.force_base_n) << "1 pu force";
}

}  // namespace
