// The plant emulator (hdl/plant_emulator.sv, Verilated) running the real plant of
// build/model/plant.json (12 flexible modes, ZOH at 50 us, per unit), Table IV:
//  - Images: the program images hold exactly the plant's matrices, quantised to 28-bit Q22.
//  - BitExact: the HDL equals the golden model on the same images, 1/2/4 lanes (unit).
//  - UpdateLatency: one ZOH update, measured by the HDL clock counter, against the paper's
//    1007 clocks, and equal to non-zeros / lanes + the pipeline overhead (latency).
//  - ClosedLoopAccuracy: fixed-point emulator vs the double-precision model in a closed loop with
//    a discrete LQR, 20,000 steps, against an error bound derived from the formats (accuracy).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include "golden/fixed_point.h"
#include "golden/mac_engine_model.h"
#include "plant_emulator_model.h"
#include "plant_reference.h"

namespace {

using amb::golden::MacEngineModel;
using amb::test::ImageSystem;
using amb::test::PlantSystem;
using amb::verilated::PlantEmulatorModel;
namespace fx = amb::fx;

constexpr double kLsb = fx::kLsbPu;
constexpr int kPaperUpdateClocks = 1007;   // Table IV: latency of one cycle, ZOH

const PlantSystem& plant() {
  static const PlantSystem p = amb::test::load_plant_system(AMB_PLANT_JSON);
  return p;
}

// The program of the build of `lanes` lanes (host/model reads its program.json).
amb::model::PlantProgram emulator_program(int lanes) {
  return amb::model::read_plant_program(PlantEmulatorModel::image_dir(lanes), lanes);
}

ImageSystem images(int lanes) {
  const PlantSystem& p = plant();
  return amb::test::decode_plant_images(PlantEmulatorModel::image_dir(lanes), lanes,
                                        static_cast<int>(p.states.size()), static_cast<int>(p.inputs.size()),
                                        static_cast<int>(p.outputs.size()));
}

TEST(PlantEmulatorImages, HoldThePlantQuantisedToQ22) {
  const PlantSystem& p = plant();
  for (int lanes : {1, 2, 4}) {
    const ImageSystem s = images(lanes);
    // every coefficient within half an LSB of the model, none lost, none invented
    EXPECT_LE((s.A - p.A).cwiseAbs().maxCoeff(), 0.5 * kLsb) << lanes << " lanes";
    EXPECT_LE((s.B - p.B).cwiseAbs().maxCoeff(), 0.5 * kLsb) << lanes << " lanes";
    EXPECT_LE((s.C - p.C).cwiseAbs().maxCoeff(), 0.5 * kLsb) << lanes << " lanes";
    if (p.D.size()) EXPECT_LE((s.D - p.D).cwiseAbs().maxCoeff(), 0.5 * kLsb) << lanes << " lanes";
    PlantEmulatorModel emu(emulator_program(lanes));
    EXPECT_EQ(s.nonzero_coefficients, emu.program().nonzero_coefficients) << lanes << " lanes";
    EXPECT_EQ(emu.n_states(), static_cast<int>(p.states.size()));
    EXPECT_EQ(emu.program().inputs, p.inputs);
    EXPECT_EQ(emu.program().outputs, p.outputs);
  }
}

TEST(PlantEmulatorTrace, WritesAnFstOnlyWhenAsked) {
  const std::filesystem::path fst = std::filesystem::path(::testing::TempDir()) / "plant_emulator_trace.fst";
  std::filesystem::remove(fst);
  {
    PlantEmulatorModel emu(emulator_program(1), fst.string());
    emu.set_input(0, 0.5);
    emu.update();
  }   // the destructor calls final() and closes the trace
  ASSERT_TRUE(std::filesystem::exists(fst));
  EXPECT_GT(std::filesystem::file_size(fst), 1000u);
  std::ifstream in(fst, std::ios::binary);
  EXPECT_EQ(in.get(), 0) << "an FST file starts with its header block (type 0)";
  std::filesystem::remove(fst);
  { PlantEmulatorModel emu(emulator_program(1)); emu.update(); }
  EXPECT_FALSE(std::filesystem::exists(fst));
}

// ---- bit-exact against the golden model on the real images -------------------------------------

TEST(PlantEmulatorBitExact, MatchesGoldenOnTheRealPlant) {
  const PlantSystem& p = plant();
  const int n = static_cast<int>(p.states.size()), m = static_cast<int>(p.inputs.size()),
            q = static_cast<int>(p.outputs.size());
  for (int lanes : {1, 2, 4}) {
    PlantEmulatorModel emu(emulator_program(lanes));
    amb::golden::MacLayout lay;
    lay.lanes = lanes;
    MacEngineModel golden(lay);
    for (int lane = 0; lane < lanes; ++lane)
      golden.load_program_memh(lane, PlantEmulatorModel::image_dir(lanes) + "/prog_lane" + std::to_string(lane) + ".memh");
    std::mt19937_64 rng(99);
    std::uniform_real_distribution<double> uni(-0.9, 0.9);
    for (int i = 0; i < n; ++i) {
      const int64_t w = PlantEmulatorModel::to_word(uni(rng));
      emu.set_state_word(i, w);
      golden.set_state(i, w);
    }
    for (int k = 0; k < 200; ++k) {   // open loop (the plant is unstable): states grow to saturation
      for (int i = 0; i < m; ++i) {
        const int64_t w = PlantEmulatorModel::to_word(uni(rng));
        emu.set_input_word(i, w);
        golden.set_input(i, w);
      }
      const auto d = emu.update();
      const auto g = golden.run();
      ASSERT_EQ(d.clocks, g.clocks);
      ASSERT_EQ(d.saturations, g.saturations) << "step " << k;
      ASSERT_FALSE(d.conflict);
      for (int i = 0; i < q; ++i) {
        ASSERT_EQ(emu.output_word(i), golden.output(i)) << lanes << " lanes, step " << k << ", y" << i;
        ASSERT_EQ(emu.output_word_from_ram(i), golden.output(i));
      }
      for (int i = 0; i < n; ++i)
        ASSERT_EQ(emu.state_word(i), golden.state(i)) << lanes << " lanes, step " << k << ", x" << i;
    }
    EXPECT_GT(emu.saturation_count(), 0u) << "the open-loop run should reach saturation";
    std::printf("[ info ] %d lanes: 200 ZOH updates of the real plant bit-exact (HDL == golden), "
                "%u saturations\n", lanes, emu.saturation_count());
  }
}

TEST(PlantEmulatorLockStep, ClockByClockEqualsUpdate) {
  // The bench owns the clock: one start per 5000-clock sample (Ts = 50 us at 100 MHz), then ticks.
  constexpr int kClocksPerSample = static_cast<int>(amb::contract::kSampleClocks);
  PlantEmulatorModel whole(emulator_program(1)), stepped(emulator_program(1));
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> uni(-0.5, 0.5);
  for (int i = 0; i < whole.n_states(); ++i) {
    const double v = uni(rng);
    whole.set_state(i, v);
    stepped.set_state(i, v);
  }
  for (int k = 0; k < 5; ++k) {
    for (int i = 0; i < whole.n_inputs(); ++i) {
      const double v = uni(rng);
      whole.set_input(i, v);
      stepped.set_input(i, v);
    }
    const auto w = whole.update();
    stepped.start_update();
    EXPECT_THROW(stepped.set_input(0, 0.0), std::logic_error);   // the port belongs to the update
    stepped.tick(1 + w.outputs_ready_clock);                      // edge 0 + up to the last output
    EXPECT_TRUE(stepped.busy());
    for (int i = 0; i < whole.n_outputs(); ++i)
      EXPECT_EQ(stepped.output_word(i), whole.output_word(i)) << "y[k] is ready before x[k+1]";
    stepped.tick(kClocksPerSample - 1 - w.outputs_ready_clock);
    ASSERT_FALSE(stepped.busy());
    EXPECT_EQ(stepped.last_update().clocks, w.clocks);
    EXPECT_EQ(stepped.last_update().outputs_ready_clock, w.outputs_ready_clock);
    EXPECT_EQ(stepped.last_update().saturations, w.saturations);
    for (int i = 0; i < whole.n_states(); ++i) ASSERT_EQ(stepped.state_word(i), whole.state_word(i));
  }
}

// ---- latency (Table IV) -------------------------------------------------------------------------

TEST(PlantEmulatorLatency, OneZohUpdate) {
  int nonzeros = 0;
  for (int lanes : {1, 2, 4}) {
    PlantEmulatorModel emu(emulator_program(lanes));
    for (int i = 0; i < emu.n_states(); ++i) emu.set_state(i, 0.01 * (i % 7 - 3));
    for (int i = 0; i < emu.n_inputs(); ++i) emu.set_input(i, 0.1);
    const auto u = emu.update();
    const auto& info = emu.program();
    nonzeros = info.nonzero_coefficients;
    EXPECT_EQ(info.pipeline_overhead, MacEngineModel::kPipelineOverhead);
    EXPECT_EQ(u.clocks, info.clocks_predicted) << lanes << " lanes: HDL counter vs compiler";
    EXPECT_EQ(u.outputs_ready_clock, info.outputs_ready_clock) << lanes << " lanes";
    EXPECT_FALSE(u.conflict);
    const int ideal = (nonzeros + lanes - 1) / lanes + MacEngineModel::kPipelineOverhead;
    std::printf("[ gate ] plant ZOH update, %d lane%s: paper %d clk (1 lane), ours %d clk "
                "(= %d non-zeros / %d lanes -> longest lane %d + overhead %d; ideal %d), outputs ready at %d clk\n",
                lanes, lanes > 1 ? "s" : "", kPaperUpdateClocks, u.clocks, nonzeros, lanes,
                u.clocks - MacEngineModel::kPipelineOverhead, MacEngineModel::kPipelineOverhead, ideal,
                u.outputs_ready_clock);
    if (lanes == 1) {
      // one lane: exactly one clock per non-zero coefficient plus the fixed pipeline overhead
      EXPECT_EQ(u.clocks, nonzeros + MacEngineModel::kPipelineOverhead);
      EXPECT_LE(u.clocks, kPaperUpdateClocks) << "Table IV: 1007 clocks";
      std::printf("[ gate ] 1 lane: paper 1007 clk, ours %d clk, margin %d clk (%.1f %%)\n", u.clocks,
                  kPaperUpdateClocks - u.clocks, 100.0 * (kPaperUpdateClocks - u.clocks) / kPaperUpdateClocks);
    } else {
      // more lanes: rows are whole (row granularity) and write-backs take turns (padding)
      EXPECT_GE(u.clocks, ideal);
      EXPECT_LE(u.clocks, ideal + info.padding + 40) << "lanes badly balanced";
    }
  }
}

// ---- closed-loop accuracy ---------------------------------------------------------------------

// Discrete LQR gain K (u = -K x) by the structure-preserving doubling algorithm for the DARE.
Eigen::MatrixXd dlqr(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                     const Eigen::MatrixXd& R) {
  const Eigen::Index n = A.rows();
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd Ak = A, Gk = B * R.ldlt().solve(B.transpose()), Hk = Q;
  for (int it = 0; it < 200; ++it) {
    const Eigen::MatrixXd W = (I + Gk * Hk).partialPivLu().inverse();
    const Eigen::MatrixXd A1 = Ak * W * Ak;
    const Eigen::MatrixXd G1 = Gk + Ak * W * Gk * Ak.transpose();
    const Eigen::MatrixXd H1 = Hk + Ak.transpose() * Hk * W * Ak;
    const double change = (H1 - Hk).cwiseAbs().maxCoeff() / std::max(1.0, H1.cwiseAbs().maxCoeff());
    Ak = A1;
    Gk = G1;
    Hk = 0.5 * (H1 + H1.transpose());
    if (change < 1e-13) break;
  }
  const Eigen::MatrixXd& P = Hk;
  const Eigen::MatrixXd K = (R + B.transpose() * P * B).ldlt().solve(B.transpose() * P * A);
  // the Riccati equation must hold
  const Eigen::MatrixXd res = A.transpose() * P * A - P + Q - A.transpose() * P * B * K;
  if (res.cwiseAbs().maxCoeff() > 1e-6 * std::max(1.0, P.cwiseAbs().maxCoeff()))
    throw std::runtime_error("dlqr: the doubling algorithm did not converge");
  return K;
}

// Upper bound of sum_{j>=0} |M^j| (elementwise): exact for j < T, then doubling with
// |M^(j+T)| <= |M^j| |M^T|, so S_2T <= S_T (I + |M^T|).
Eigen::MatrixXd abs_power_sum_bound(const Eigen::MatrixXd& M) {
  const Eigen::Index n = M.rows();
  Eigen::MatrixXd S = Eigen::MatrixXd::Identity(n, n), P = Eigen::MatrixXd::Identity(n, n);
  for (int j = 1; j <= 1024; ++j) {
    P = M * P;
    if (j < 1024) S += P.cwiseAbs();
  }
  for (int it = 0; it < 64 && P.cwiseAbs().maxCoeff() > 1e-13; ++it) {
    S += S * P.cwiseAbs();
    P = P * P;
  }
  if (P.cwiseAbs().maxCoeff() > 1e-13) throw std::runtime_error("closed loop not stable enough to bound");
  // tail: sum_{m>=1} S |P|^m <= S |P| / (1 - ||P||_inf) with ||P|| <= 1e-13 * n
  const double tail = n * P.cwiseAbs().maxCoeff();
  return S * (1.0 + 2.0 * tail);
}

TEST(PlantEmulatorAccuracy, ClosedLoopAgainstDoublePrecision) {
  const PlantSystem& p = plant();
  const ImageSystem q = images(1);
  const Eigen::Index n = p.A.rows(), m = p.B.cols(), ny = p.C.rows();
  // control inputs: the coil current references (inputs named i_c.*); the rest (disturbance
  // forces) are driven by a seeded random step sequence.
  std::vector<int> control, disturb;
  for (int i = 0; i < static_cast<int>(m); ++i)
    (p.inputs[i].rfind("i_c.", 0) == 0 ? control : disturb).push_back(i);
  ASSERT_FALSE(control.empty()) << "plant.json has no i_c.* inputs to control with";
  Eigen::MatrixXd Bc(n, static_cast<Eigen::Index>(control.size()));
  for (std::size_t c = 0; c < control.size(); ++c) Bc.col(c) = p.B.col(control[c]);
  const Eigen::MatrixXd K = dlqr(p.A, Bc, Eigen::MatrixXd::Identity(n, n),
                                 Eigen::MatrixXd::Identity(Bc.cols(), Bc.cols()));
  // closed-loop error dynamics: e[k+1] = (A - Bc K) e[k] + delta[k]
  const Eigen::MatrixXd M = p.A - Bc * K;
  const double rho = M.eigenvalues().cwiseAbs().maxCoeff();
  ASSERT_LT(rho, 1.0) << "LQR did not stabilise the plant";
  Eigen::MatrixXd Dc(ny, Bc.cols());
  for (std::size_t c = 0; c < control.size(); ++c) Dc.col(c) = p.D.col(control[c]);
  const Eigen::MatrixXd My = p.C - Dc * K;

  const Eigen::MatrixXd dA = (q.A - p.A).cwiseAbs(), dB = (q.B - p.B).cwiseAbs();
  const Eigen::MatrixXd dC = (q.C - p.C).cwiseAbs(), dD = (q.D - p.D).cwiseAbs();
  const Eigen::VectorXd b_row = p.B.cwiseAbs().rowwise().sum(), d_row = p.D.cwiseAbs().rowwise().sum();

  PlantEmulatorModel emu(emulator_program(1));
  const auto t0 = std::chrono::steady_clock::now();
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> force(-0.5, 0.5);
  constexpr int kSteps = 20000;
  Eigen::VectorXd x_ref = Eigen::VectorXd::Zero(n), u_ref(m), u_fx(m), x_fx(n), d(disturb.size());
  Eigen::VectorXd delta_x = Eigen::VectorXd::Zero(n), delta_y = Eigen::VectorXd::Zero(ny);
  Eigen::VectorXd err_x = Eigen::VectorXd::Zero(n), err_y = Eigen::VectorXd::Zero(ny);
  double peak_x = 0.0, peak_u = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) x_fx(i) = emu.state(static_cast<int>(i));   // 0, as x_ref
  for (int k = 0; k < kSteps; ++k) {
    if (k % 1000 == 0)
      for (Eigen::Index i = 0; i < d.size(); ++i) d(i) = force(rng);
    // the host's feedback from the emulator's state, rounded to the input format
    const Eigen::VectorXd uc_fx = -K * x_fx, uc_ref = -K * x_ref;
    for (std::size_t c = 0; c < control.size(); ++c) {
      u_fx(control[c]) = uc_fx(c);
      u_ref(control[c]) = uc_ref(c);
    }
    for (std::size_t c = 0; c < disturb.size(); ++c) u_fx(disturb[c]) = u_ref(disturb[c]) = d(c);
    for (Eigen::Index i = 0; i < m; ++i) {
      const int64_t w = PlantEmulatorModel::to_word(u_fx(i));   // throws if |u| leaves [-2, 2)
      emu.set_input_word(static_cast<int>(i), w);
      u_fx(i) = static_cast<double>(w) * kLsb;
    }
    // per-step error sources (formats): coefficient quantisation times the actual variables,
    // input rounding (0.5 LSB through B), write-back rounding (0.5 LSB)
    delta_x = delta_x.cwiseMax(dA * x_fx.cwiseAbs() + dB * u_fx.cwiseAbs() + 0.5 * kLsb * b_row +
                               Eigen::VectorXd::Constant(n, 0.5 * kLsb));
    delta_y = delta_y.cwiseMax(dC * x_fx.cwiseAbs() + dD * u_fx.cwiseAbs() + 0.5 * kLsb * d_row +
                               Eigen::VectorXd::Constant(ny, 0.5 * kLsb));
    const auto r = emu.update();
    ASSERT_EQ(r.saturations, 0) << "step " << k << ": the bound assumes no saturation";
    const Eigen::VectorXd y_ref = p.C * x_ref + p.D * u_ref;
    for (Eigen::Index i = 0; i < ny; ++i)
      err_y(i) = std::max(err_y(i), std::abs(emu.output(static_cast<int>(i)) - y_ref(i)));
    x_ref = p.A * x_ref + p.B * u_ref;
    peak_x = std::max(peak_x, x_ref.cwiseAbs().maxCoeff());
    peak_u = std::max(peak_u, u_ref.cwiseAbs().maxCoeff());
    for (Eigen::Index i = 0; i < n; ++i) {
      x_fx(i) = emu.state(static_cast<int>(i));   // x_fx[k+1], also the next step's feedback
      err_x(i) = std::max(err_x(i), std::abs(x_fx(i) - x_ref(i)));
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ info ] %llu clocks in %.2f s with the host loop: %.1f M clocks/s (Release, no threads)\n",
              static_cast<unsigned long long>(emu.clocks()), seconds, emu.clocks() / seconds * 1e-6);
  const Eigen::MatrixXd S = abs_power_sum_bound(M);
  const Eigen::VectorXd bound_x = S * delta_x;
  const Eigen::VectorXd bound_y = My.cwiseAbs() * bound_x + delta_y;
  Eigen::Index worst_x = 0, worst_y = 0;
  (err_x.array() / bound_x.array()).maxCoeff(&worst_x);
  (err_y.array() / bound_y.array()).maxCoeff(&worst_y);
  std::printf("[ info ] LQR closed loop, %d steps (%.2f s of plant time): peak |x| %.3f pu, peak |u| %.3f pu, "
              "closed-loop spectral radius %.6f\n", kSteps, kSteps * p.ts_s, peak_x, peak_u, rho);
  Eigen::Index largest_x = 0, largest_y = 0;
  err_x.maxCoeff(&largest_x);
  err_y.maxCoeff(&largest_y);
  std::printf("[ gate ] states: paper 'very good agreement' with Matlab (no figure); ours max |x_fx - x_double| "
              "%.3g pu (%.0f LSB) at %s, bound there %.0f LSB (from the 24/28/22-bit formats); closest to its bound: "
              "%s %.0f LSB of %.0f LSB, margin %.0f LSB\n",
              err_x(largest_x), err_x(largest_x) / kLsb, p.states[largest_x].c_str(), bound_x(largest_x) / kLsb,
              p.states[worst_x].c_str(), err_x(worst_x) / kLsb, bound_x(worst_x) / kLsb,
              (bound_x(worst_x) - err_x(worst_x)) / kLsb);
  std::printf("[ gate ] outputs: ours max |y_fx - y_double| %.3g pu (%.0f LSB) at %s, bound there %.0f LSB; "
              "closest to its bound: %s %.0f LSB of %.0f LSB, margin %.0f LSB\n",
              err_y(largest_y), err_y(largest_y) / kLsb, p.outputs[largest_y].c_str(), bound_y(largest_y) / kLsb,
              p.outputs[worst_y].c_str(), err_y(worst_y) / kLsb, bound_y(worst_y) / kLsb,
              (bound_y(worst_y) - err_y(worst_y)) / kLsb);
  for (Eigen::Index i = 0; i < n; ++i) EXPECT_LE(err_x(i), bound_x(i)) << p.states[i];
  for (Eigen::Index i = 0; i < ny; ++i) EXPECT_LE(err_y(i), bound_y(i)) << p.outputs[i];
  // the loop must really move the plant, or the comparison says nothing
  EXPECT_GT(peak_x, 0.05);
}

}  // namespace
