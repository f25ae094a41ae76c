// The HDL controller against the float reference (host/controller: the same discrete controller
// in double), every variant, 10,000 samples in a closed loop with the linear per-unit plant.
//
// Bound derivation (the formats of Table IV; controller_bench.cpp implements it):
//
// 1. One step. The float reference is stepped from the HDL's own state x[k] with the HDL's own
//    input words u[k], so the only differences are those of this step. An output row of the
//    engine computes sum_j c_q,j v_j exactly and rounds once to the nearest Q22 word (round half
//    up), where each coefficient c_q,j is the nearest Q5.22 value of the float c_j (a dropped
//    coefficient, |c_j| < 2^-23, counts as quantised to 0). Hence for row m
//        |y_hdl,m - y_float,m| <= 2^-23 (1 + sum_{j: c_j != 0} |v_j|).
//    With the compensation, DAC word j is the interpolation of (F_r[j], x_b[j]): with L_F, L_x the
//    largest slopes of the float table along force and position (a bilinear interpolant is
//    Lipschitz with them along each axis),
//        |i_hdl - i_float| <= L_F (dF + eF) + L_x (dx + ex) + 2^-17 + 2^-17 M + 2^-23
//    dF, dx: the row bounds above for F_r[j] and x_b[j];
//    eF, ex: the HDL's cell coordinate against the float one: offset rounding (1/2 offset),
//            the scale word's rounding, the truncation of the product (2^-16 cell), the clamp
//            just inside the last cell (one offset), and the range words (2 x 2^-23 pu);
//    2^-17: the Q2.16 table entries (half an LSB; the area weights are >= 0 and sum to 1);
//    2^-17 M: the one rounded area (A_o,hi, 2^-17 at most; the others follow from it exactly, so
//            the weight errors are +e, -e, -e, +e) times M, the largest |i11 - i12 - i21 + i22|;
//    2^-23: the rounding of the sum to Q1.22. The +-1 pu limit is the same in both.
//    Checked for every sample and channel: error <= bound.
//
// 2. Free running (linear variants). The HDL loop and a float loop (float controller, its own
//    plant, the same scenario) run side by side; their difference obeys the linear closed loop
//    driven by the per-sample perturbations of 1. (ADC rounding 2^-23; every state and output row
//    with the bound of 1., evaluated at the run's largest |x_j| and |u_j|), so the output error is
//    at most sum_l |C_cl A_cl^l G| delta + |H| delta (see propagated_bound in controller_bench.cpp).
//    The compensated variant has a nonlinear element in the loop: its free-running difference is
//    printed, and bounded only through the one-step check.
#include <gtest/gtest.h>

#include <cstdio>

#include "controller_bench.h"

namespace {

namespace t = amb::test;

constexpr int kSamples = 10000;

class ControllerAccuracy : public ::testing::TestWithParam<std::string> {};

TEST_P(ControllerAccuracy, AgainstFloatReference) {
  const t::AccuracyResult r = t::measure_accuracy(GetParam(), kSamples, 4242);
  std::printf("accuracy %-22s one step: max %.3g pu, bound <= %.3g pu, min margin %.3g pu, %d violations\n",
              r.variant.c_str(), r.one_step_max_pu, r.one_step_max_bound_pu, r.one_step_min_margin_pu,
              r.one_step_violations);
  if (r.closed_loop_bound_pu >= 0)
    std::printf("accuracy %-22s free running: max %.3g pu, propagated bound %.3g pu (margin %.3g pu), "
                "closed-loop spectral radius %.6f\n",
                r.variant.c_str(), r.closed_loop_max_pu, r.closed_loop_bound_pu,
                r.closed_loop_bound_pu - r.closed_loop_max_pu, r.closed_loop_spectral_radius);
  else
    std::printf("accuracy %-22s free running: max %.3g pu (nonlinear interpolator in the loop: no propagated "
                "bound)\n",
                r.variant.c_str(), r.closed_loop_max_pu);
  std::printf("accuracy %-22s largest |state| %.3g pu, |output| %.3g pu; saturations mac %u interp %u, clamps %u\n",
              r.variant.c_str(), r.max_state_pu, r.max_output_pu, r.mac_saturations, r.interp_saturations,
              r.interp_clamps);
  // The derivation holds only for a loop without saturation (a saturated row or current is
  // another signal, not a rounding of the same one): the scenario must keep the loop linear.
  EXPECT_EQ(r.mac_saturations, 0u) << "the closed-loop scenario saturated an engine row";
  EXPECT_EQ(r.interp_saturations, 0u) << "the closed-loop scenario saturated the interpolated current";
  EXPECT_EQ(r.overruns, 0u);
  EXPECT_EQ(r.dac_missing, 0u);
  EXPECT_EQ(r.one_step_violations, 0) << "one-step error above its bound (min margin " << r.one_step_min_margin_pu
                                      << " pu)";
  EXPECT_GT(r.one_step_max_pu, 0.0) << "no difference at all: the comparison cannot be working";
  if (!r.compensated) {
    EXPECT_LT(r.closed_loop_spectral_radius, 1.0) << "the closed loop with the plant is unstable";
    EXPECT_LE(r.closed_loop_max_pu, r.closed_loop_bound_pu);
  }
}

// Without controller.json there is nothing to instantiate: say why instead of passing quietly.
TEST(ControllerAccuracyModel, ControllerVariantsPresent) { ASSERT_EQ(t::variants_problem(), ""); }
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(ControllerAccuracy);

INSTANTIATE_TEST_SUITE_P(Variants, ControllerAccuracy, ::testing::ValuesIn(t::variants()),
                         [](const ::testing::TestParamInfo<std::string>& info) { return info.param; });

}  // namespace
