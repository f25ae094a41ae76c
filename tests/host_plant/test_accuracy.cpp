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
struct LinearLimit {
  double worst = 0.0, largest = 0.0, step_s = 0.0;
  double floor = 0.0;  // the reference's own uncertainty: its change when A's entries move by one ulp
  int steps = 0, delay = 0;
};
LinearLimit linear_limit(amb::plant::StepMethod method) {
  const auto& m = amb_test::model();
  PlantOptions o = amb_test::quiet_options();
  o.linear_forces = true;
  o.touchdown = false;
  o.step_method = method;
  Plant plant(m, o);
  const json cont = read_json(amb_test::model_dir() / "plant.json")["continuous"];
  const Eigen::MatrixXd a = to_matrix(cont["A"]), b = to_matrix(cont["B"]), c = to_matrix(cont["C"]);
  const Eigen::Index n = a.rows(), nu = b.cols();
  EXPECT_EQ(nu, 6) << "inputs: 4 control currents, 2 disturbance forces";
  Eigen::MatrixXd block = Eigen::MatrixXd::Zero(n + nu, n + nu);
  block.topLeftCorner(n, n) = a * plant.step_s();
  block.topRightCorner(n, nu) = b * plant.step_s();
  const Eigen::MatrixXd phi = block.exp();
  const Eigen::MatrixXd ad = phi.topLeftCorner(n, n), bd = phi.topRightCorner(n, nu);
  // The same with every entry of A off by one unit in the last place (+ or -, four fixed patterns;
  // the largest change counts): how well a model written to and read from double precision
  // defines the response at all.
  constexpr int kPatterns = 4;
  std::vector<Eigen::MatrixXd> ad_ulp, bd_ulp;
  uint64_t lcg = 12345;
  for (int p = 0; p < kPatterns; ++p) {
    Eigen::MatrixXd moved = block;
    for (Eigen::Index k = 0; k < n; ++k)
      for (Eigen::Index j = 0; j < n; ++j) {
        lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
        moved(k, j) *= 1.0 + ((lcg >> 63) ? 0x1p-52 : -0x1p-52);
      }
    const Eigen::MatrixXd phi_ulp = moved.exp();
    ad_ulp.push_back(phi_ulp.topLeftCorner(n, n));
    bd_ulp.push_back(phi_ulp.topRightCorner(n, nu));
  }

  const double i_max = m.current_base_a;
  const Axes reference{0.02 * i_max, -0.01 * i_max, 0.0, 0.015 * i_max};  // a small current step
  const double dist_x = 5.0, dist_y = -3.0;                                // and a disturbance (N)
  plant.set_current_reference_a(reference);
  plant.set_disturbance_n(dist_x, dist_y);
  LinearLimit r;
  r.step_s = plant.step_s();
  r.delay = static_cast<int>(std::lround(m.modulation_delay_s / plant.step_s()));

  Eigen::VectorXd x = Eigen::VectorXd::Zero(n), u(nu);
  std::vector<Eigen::VectorXd> x_ulp(kPatterns, x);
  double ulp_worst = 0.0;
  r.steps = static_cast<int>(std::lround(5e-3 / plant.step_s()));  // 5 ms open loop (unstable: k_x)
  for (int k = 0; k < r.steps; ++k) {
    for (int a_ = 0; a_ < 4; ++a_) u(a_) = k >= r.delay ? reference[a_] : 0.0;
    u(4) = dist_x;
    u(5) = dist_y;
    x = ad * x + bd * u;
    plant.step();
    const Eigen::VectorXd y = c * x;
    for (int p = 0; p < kPatterns; ++p) {
      x_ulp[p] = ad_ulp[p] * x_ulp[p] + bd_ulp[p] * u;
      const Eigen::VectorXd y_ulp = c * x_ulp[p];
      for (int s = 0; s < 4; ++s) ulp_worst = std::max(ulp_worst, std::abs(y_ulp(s) - y(s)));
    }
    for (int s = 0; s < 4; ++s) {
      r.worst = std::max(r.worst, std::abs(plant.sensor_displacement_m()[s] - y(s)));
      r.largest = std::max(r.largest, std::abs(y(s)));
    }
  }
  r.floor = ulp_worst / r.largest;
  return r;
}

TEST(AccuracyLinearLimit, SensorResponseMatchesTheZohSolution) {
  const LinearLimit r = linear_limit(amb::plant::StepMethod::kRk4);
  const double relative = r.worst / r.largest;
  std::cout << "    RK4, linear limit over 5 ms (" << r.steps << " steps of " << r.step_s * 1e6
            << " us, delay " << r.delay << " steps): largest sensor response " << r.largest * 1e6 << " um, max error "
            << r.worst * 1e12 << " pm = " << relative << " of it; bound 1e-6, margin " << 1e-6 / relative << "x\n";
  EXPECT_GT(r.largest, 1e-6) << "the test must move the rotor";
  EXPECT_LT(relative, 1e-6);
}

// The transition method in the linear limit: its Phi and Gamma are the exact ZOH discretisation of
// the same continuous system, assembled by the plant from the modal matrices (M^-1 K, M^-1 C,
// shapes, k_i, k_x, loop, filter) instead of read from plant.json's A and B, so the two differ by
// rounding only. Bound: the reference's own uncertainty, the change of its response when every
// entry of A moves by one ulp (computed above, the largest of four sign patterns; ~1e-11 of the response: the 5 ms open loop is
// unstable and amplifies it). RK4 (9e-10) fails this bound by far.
TEST(AccuracyLinearLimit, TransitionMatchesTheZohSolution) {
  const LinearLimit r = linear_limit(amb::plant::StepMethod::kTransition);
  const double relative = r.worst / r.largest;
  std::cout << "    transition, linear limit over 5 ms (" << r.steps << " steps): largest sensor response "
            << r.largest * 1e6 << " um, max error " << r.worst * 1e15 << " fm = " << relative << " of it; bound "
            << "(the reference's change under one ulp of A) " << r.floor << ", margin " << r.floor / relative << "x\n";
  EXPECT_GT(r.largest, 1e-6) << "the test must move the rotor";
  EXPECT_GT(r.floor, 0.0);
  EXPECT_LT(r.floor, 1e-10) << "the reference must be well defined";
  EXPECT_LT(relative, r.floor);
}

// Integrator error: the full nonlinear plant (force field, delay, unbalance at 6000 rpm, process
// noise, a disturbance step, a PD controller at Ts) at the default step against the same plant at
// a 20x finer step (25 clocks). RK4's global error scales with h^4, so the fine run is 1.6e5 times
// more accurate and the difference is the default step's own error. Bound 1e-6 of the largest
// sensor response, as for the linear limit (a second-order method: 4e-5).
struct ClosedLoopRun {
  std::vector<Axes> sensor;  // per sample
  uint64_t fallback_steps = 0;
};
ClosedLoopRun closed_loop(int step_clocks, amb::plant::StepMethod method, bool linear_forces = false) {
  const auto& m = amb_test::model();
  PlantOptions o = m.defaults;
  o.step_clocks = step_clocks;
  o.step_method = method;
  o.linear_forces = linear_forces;
  o.measurement_std_m = 0.0;  // only the sensor read-out is compared; the ADC noise is drawn per step
  o.speed_rpm = 6000.0;
  Plant plant(m, o);
  amb_test::PdController pd(m);
  const int per_sample = static_cast<int>(std::lround(m.ts_s / plant.step_s()));
  ClosedLoopRun run;
  const int samples = static_cast<int>(std::lround(20e-3 / m.ts_s));
  for (int n = 0; n < samples; ++n) {
    if (n == samples / 4) plant.set_disturbance_n(0.2 * m.force_base_n, 0.0);
    plant.set_current_reference_a(pd.update(plant.sensor_displacement_m()));
    for (int k = 0; k < per_sample; ++k) plant.step();
    run.sensor.push_back(plant.sensor_displacement_m());
  }
  EXPECT_FALSE(plant.touchdown().any());
  run.fallback_steps = plant.rk4_fallback_steps();
  return run;
}

// Largest |a - b| over the samples and sensors, and the largest |b|.
std::pair<double, double> difference(const std::vector<Axes>& a, const std::vector<Axes>& b) {
  double worst = 0.0, largest = 0.0;
  for (size_t k = 0; k < b.size(); ++k)
    for (int s = 0; s < 4; ++s) {
      worst = std::max(worst, std::abs(a[k][s] - b[k][s]));
      largest = std::max(largest, std::abs(b[k][s]));
    }
  return {worst, largest};
}

TEST(AccuracyIntegrator, DefaultStepAgainstA20xFinerStep) {
  const auto& m = amb_test::model();
  const int coarse_clocks = m.defaults.step_clocks, fine_clocks = coarse_clocks / 20;
  ASSERT_EQ(fine_clocks * 20, coarse_clocks);
  const auto coarse = closed_loop(coarse_clocks, amb::plant::StepMethod::kRk4).sensor;
  const auto fine = closed_loop(fine_clocks, amb::plant::StepMethod::kRk4).sensor;
  const auto [worst, largest] = difference(coarse, fine);
  const double relative = worst / largest;
  std::cout << "    RK4 step " << coarse_clocks << " vs " << fine_clocks << " clocks over 20 ms (closed loop, "
            << "nonlinear): largest response " << largest * 1e6 << " um, max difference " << worst * 1e12
            << " pm = " << relative << " of it; bound 1e-6, margin " << 1e-6 / relative << "x\n";
  EXPECT_GT(largest, 1e-6);
  EXPECT_LT(relative, 1e-6);
}

// The transition step on the same closed-loop nonlinear run, against RK4 at 25 clocks (its error
// ~1e-11 of the response, so the reference is exact here). The linear part is exact; the only
// approximation is the force-field residual F(i, x) - (k_i i + k_x x) held over each step at its
// value at the predicted mid-step state: the midpoint rule, local error ~h^3/24 of its second
// derivative, so the global error is of second order. Checked: halving the step must cut the
// error by more than 3 (4 for second order; a residual held at its start-of-step value is first
// order, 2). Bound: the plant's accuracy gate 1e-6 of the largest response, as for RK4 above; the
// residual drives only a small part of the response (printed: vs a linear-forces run), which is
// why a second-order treatment of it passes a gate that a second-order integration of the whole
// state fails.
TEST(AccuracyIntegrator, TransitionAgainstAFineRk4Reference) {
  const auto& m = amb_test::model();
  using amb::plant::StepMethod;
  const int coarse_clocks = m.defaults.step_clocks, fine_clocks = coarse_clocks / 20;
  const auto fine = closed_loop(fine_clocks, StepMethod::kRk4).sensor;
  const ClosedLoopRun coarse = closed_loop(coarse_clocks, StepMethod::kTransition);
  const ClosedLoopRun half = closed_loop(coarse_clocks / 2, StepMethod::kTransition);
  const auto linear = closed_loop(fine_clocks, StepMethod::kRk4, true).sensor;
  const auto [worst, largest] = difference(coarse.sensor, fine);
  const auto [worst_half, largest_half] = difference(half.sensor, fine);
  const auto [nonlinear, unused] = difference(linear, fine);
  (void)largest_half;
  (void)unused;
  const double relative = worst / largest, ratio = worst / worst_half;
  std::cout << "    transition step " << coarse_clocks << " clocks vs RK4 at " << fine_clocks << " over 20 ms (closed loop, "
            << "nonlinear): largest response " << largest * 1e6 << " um, max difference " << worst * 1e12
            << " pm = " << relative << " of it; bound 1e-6, margin " << 1e-6 / relative << "x\n";
  std::cout << "    at " << coarse_clocks / 2 << " clocks: " << worst_half * 1e12 << " pm; error ratio for half the step "
            << ratio << " (second order: 4, first: 2; gate > 3); the force field's part of the response (vs linear "
            << "forces) " << nonlinear * 1e6 << " um; RK4 fallback steps " << coarse.fallback_steps << "\n";
  EXPECT_EQ(coarse.fallback_steps, 0u) << "the rotor stays far from the retainers";
  EXPECT_GT(largest, 1e-6);
  EXPECT_LT(relative, 1e-6);
  EXPECT_GT(ratio, 3.0);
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
