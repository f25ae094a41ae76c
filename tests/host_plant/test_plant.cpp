// The plant's behaviour: converters, delay, determinism, touchdown, unbalance, gravity, cost.
#include <gtest/gtest.h>

#include <ctime>
#include <cmath>
#include <complex>
#include <vector>

#include "alloc_counter.h"
#include "common.h"
#include "plant/sensor_filter.h"

namespace {

using amb::plant::Axes;
using amb::plant::Plant;
using amb::plant::PlantOptions;
using amb::plant::Words;
constexpr double kPi = 3.14159265358979323846;

int32_t q22(double pu) { return static_cast<int32_t>(std::lround(std::ldexp(pu, 22))); }

TEST(Converters, AdcWordIsTheNearestCodeInQ22) {
  PlantOptions o = amb_test::quiet_options();
  o.touchdown = false;
  Plant plant(amb_test::model(), o);
  const double x0 = amb_test::model().position_base_m;
  // 0.1 pu at bearing A x: the sensors see their own displacement; read it and quantise by hand.
  plant.place_rotor_m({0.1 * x0, -0.3 * x0, 0.05 * x0, 0.0});
  const double lsb = 2.0 * o.adc_range_pu / std::ldexp(1.0, o.adc_bits);
  for (int s = 0; s < amb::plant::kAxes; ++s) {
    const double pu = plant.sensor_displacement_m()[s] / x0;
    const auto code = static_cast<int64_t>(std::floor(pu / lsb + 0.5));
    EXPECT_EQ(plant.adc_words()[s], static_cast<int32_t>(code * std::lround(std::ldexp(lsb, 22)))) << "sensor " << s;
  }
  EXPECT_NE(plant.adc_words()[0], 0);
  // Beyond the ADC range the code saturates at the range.
  plant.place_rotor_m({1.2 * x0, -1.5 * x0, 0.0, 0.0});
  EXPECT_EQ(plant.adc_words()[0], q22(o.adc_range_pu - lsb));
  EXPECT_EQ(plant.adc_words()[1], q22(-o.adc_range_pu));
}

TEST(Converters, DacWordsToAmperes) {
  Plant plant(amb_test::model(), amb_test::quiet_options());
  const auto& o = plant.options();
  const double i_max = amb_test::model().current_base_a;
  const double lsb = 2.0 * o.dac_range_pu / std::ldexp(1.0, o.dac_bits);
  // 0.5 pu; 1.5 pu (clipped by the amplifiers); -0.25 pu as an unsigned 24-bit port word; 1 Q22 LSB.
  plant.set_current_reference_words({q22(0.5), q22(1.5), (1 << 24) - q22(0.25), 1});
  EXPECT_DOUBLE_EQ(plant.current_reference_a()[0], 0.5 * i_max);
  EXPECT_DOUBLE_EQ(plant.current_reference_a()[1], (o.dac_range_pu - lsb) * i_max);
  EXPECT_DOUBLE_EQ(plant.current_reference_a()[2], -0.25 * i_max);
  EXPECT_DOUBLE_EQ(plant.current_reference_a()[3], 0.0) << "below half a DAC LSB";
  plant.set_current_reference_words({q22(lsb * 0.5), q22(-lsb * 0.5), q22(lsb * 0.49), q22(-lsb * 0.51)});
  EXPECT_DOUBLE_EQ(plant.current_reference_a()[0], lsb * i_max) << "round half up";
  EXPECT_DOUBLE_EQ(plant.current_reference_a()[1], 0.0) << "round half up";
  EXPECT_DOUBLE_EQ(plant.current_reference_a()[2], 0.0);
  EXPECT_DOUBLE_EQ(plant.current_reference_a()[3], -lsb * i_max);
}

TEST(CurrentLoop, ModulationDelayIsWholeSteps) {
  PlantOptions o = amb_test::quiet_options();
  Plant plant(amb_test::model(), o);
  const int delay_steps = static_cast<int>(std::lround(amb_test::model().modulation_delay_s / plant.step_s()));
  std::cout << "    modulation delay " << amb_test::model().modulation_delay_s * 1e6 << " us = " << delay_steps
            << " steps of " << plant.step_s() * 1e6 << " us\n";
  ASSERT_GE(delay_steps, 1);
  plant.set_current_reference_a({1.0, 0.0, 0.0, 0.0});
  for (int k = 0; k < delay_steps; ++k) plant.step();
  EXPECT_EQ(plant.coil_current_a()[0], 0.0) << "the reference has not reached the loop yet";
  plant.step();
  EXPECT_GT(plant.coil_current_a()[0], 0.0);
  // Settles at the loop's DC gain Gp / (R + Gp) of (3).
  for (int k = 0; k < 1000; ++k) plant.step();
  const auto& m = amb_test::model();
  const double dc_gain = -(m.loop_c * m.loop_a.inverse() * m.loop_b)(0, 0) + m.loop_d(0, 0);
  EXPECT_NEAR(plant.coil_current_a()[0], dc_gain, 1e-9);

  o.modulation_delay = false;
  Plant no_delay(m, o);
  no_delay.set_current_reference_a({1.0, 0.0, 0.0, 0.0});
  no_delay.step();
  EXPECT_GT(no_delay.coil_current_a()[0], 0.0);
}

std::vector<Words> run_adc(uint64_t seed, int steps) {
  PlantOptions o = amb_test::model().defaults;  // noise on, nonlinear field, touchdown
  o.seed = seed;
  o.speed_rpm = 3000.0;  // with unbalance
  Plant plant(amb_test::model(), o);
  amb_test::PdController pd(amb_test::model());
  std::vector<Words> words;
  const int per_sample = static_cast<int>(std::lround(amb_test::model().ts_s / plant.step_s()));
  for (int k = 0; k < steps; ++k) {
    if (k % per_sample == 0) {
      Axes x;
      for (int s = 0; s < 4; ++s) x[s] = std::ldexp(plant.adc_words()[s], -22) * amb_test::model().position_base_m;
      const Axes i = pd.update(x);
      Words w;
      for (int a = 0; a < 4; ++a) w[a] = q22(i[a] / amb_test::model().current_base_a);
      plant.set_current_reference_words(w);
    }
    plant.step();
    words.push_back(plant.adc_words());
  }
  return words;
}

TEST(Determinism, SameSeedSameBitsOtherSeedOtherBits) {
  const auto a = run_adc(7, 3000);
  const auto b = run_adc(7, 3000);
  const auto c = run_adc(8, 3000);
  EXPECT_EQ(a, b) << "same seed must give the same ADC words";
  long differ = 0;
  for (size_t k = 0; k < a.size(); ++k) differ += a[k] != c[k];
  std::cout << "    seeds 7 vs 8: " << differ << " of " << a.size() << " ADC samples differ\n";
  EXPECT_GT(differ, static_cast<long>(a.size() / 2)) << "another seed must give other noise";

  // reset() starts the same sequence again.
  PlantOptions o = amb_test::model().defaults;
  o.seed = 3;
  Plant plant(amb_test::model(), o);
  std::vector<Words> first, second;
  for (int k = 0; k < 200; ++k) { plant.step(); first.push_back(plant.adc_words()); }
  plant.reset();
  for (int k = 0; k < 200; ++k) { plant.step(); second.push_back(plant.adc_words()); }
  EXPECT_EQ(first, second);
}

// Both step methods, with the rotor held by the PD stand-in at Ts (away from the retainers, so the
// transition method takes no RK4 steps), at 6000 rpm with unbalance and at standstill (where the x
// and y planes decouple), with gravity and noise.
TEST(Cost, StepAllocatesNothing) {
  using amb::plant::StepMethod;
  for (const auto& [method, speed_rpm] : {std::pair{StepMethod::kRk4, 6000.0}, std::pair{StepMethod::kTransition, 6000.0},
                                          std::pair{StepMethod::kRk4, 0.0}, std::pair{StepMethod::kTransition, 0.0}}) {
    PlantOptions o = amb_test::model().defaults;
    o.speed_rpm = speed_rpm;
    o.gravity = true;
    o.step_method = method;
    Plant plant(amb_test::model(), o);
    amb_test::PdController pd(amb_test::model());
    const int per_sample = static_cast<int>(std::lround(amb_test::model().ts_s / plant.step_s()));
    plant.set_disturbance_n(50.0, -20.0);
    auto run = [&](int steps) {
      for (int k = 0; k < steps; ++k) {
        if (plant.steps() % static_cast<uint64_t>(per_sample) == 0)
          plant.set_current_reference_a(pd.update(plant.sensor_displacement_m()));
        plant.step();
      }
    };
    run(1);
    amb_test::start_counting_allocations();
    run(1000);
    const long allocations = amb_test::stop_counting_allocations();
    EXPECT_EQ(allocations, 0) << "Plant::step() (" << step_method_name(method) << ") must not allocate";

    // CPU time of this thread, not wall time: the machine is shared, other jobs must not count.
    auto cpu_us = [] {
      timespec t{};
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
      return t.tv_sec * 1e6 + t.tv_nsec * 1e-3;
    };
    const int steps = 50000;  // 0.25 s: the PD stand-in holds the rotor for ~0.6 s (slow spillover)
    const double t0 = cpu_us();
    run(steps);
    const double us = (cpu_us() - t0) / steps;
    const double sample_us = us * amb_test::model().ts_s / plant.step_s();
    std::cout << "    one plant step, " << step_method_name(method) << " (" << plant.step_s() * 1e6
              << " us simulated, " << o.speed_rpm << " rpm): " << us << " us of CPU; per Ts: " << sample_us
              << " us (a Verilated controller takes ~256 us per Ts at 19.5 M clocks/s)";
    if (method == amb::plant::StepMethod::kTransition)
      std::cout << "; " << plant.transition_blocks() << " block(s), " << plant.transition_multiplications()
                << " multiplications";
    std::cout << "\n";
    // Printed, not gated: speed is measured by the benchmark (scripts/bench_speed.sh), not by a
    // timed unit test on a shared machine.
    EXPECT_FALSE(plant.touchdown().any());
    if (method == amb::plant::StepMethod::kTransition) {
      EXPECT_EQ(plant.rk4_fallback_steps(), 0u);
    }
  }
}

TEST(Touchdown, WithoutCurrentTheRotorLandsOnTheRetainersUnderGravity) {
  const auto& m = amb_test::model();
  PlantOptions o = amb_test::quiet_options();
  o.gravity = true;
  Plant plant(m, o);
  const double c = o.touchdown_clearance_m, x0 = m.air_gap_m, k = o.touchdown_stiffness_n_per_m;
  double worst = 0.0, impact_speed = 0.0, previous = 0.0;
  for (int n = 0; n < 20000; ++n) {  // 100 ms, zero current reference
    plant.step();
    const double y = plant.bearing_displacement_m()[1];
    if (!plant.touchdown().touched[0]) impact_speed = std::abs(y - previous) / plant.step_s();
    previous = y;
    for (double d : plant.bearing_displacement_m()) worst = std::max(worst, std::abs(d));
    ASSERT_LT(worst, x0) << "the rotor went beyond the air gap";
  }
  const auto& td = plant.touchdown();
  // Resting: the retainer carries the weight share and the magnets' pull at the resting position,
  // F(0, c + d) + W / 2 = k d (fixed point; the pull grows slowly with d).
  const amb::plant::ForceField field(m.force_field);
  const double weight_share = 0.5 * m.mass(0, 0) * o.gravity_m_s2;  // modal mass of the translation mode = rotor mass
  double resting = 0.0;
  for (int it = 0; it < 50; ++it) resting = (field.force(0.0, c + resting) + weight_share) / k;
  // Impact: a mass of half the rotor on the contact spring with the resting load, undamped, at the
  // measured impact speed, overshoots to d_s + sqrt(d_s^2 + m v^2 / k); damping only lowers it.
  const double half_mass = 0.5 * m.mass(0, 0);
  const double impact_bound = resting + std::sqrt(resting * resting + half_mass * impact_speed * impact_speed / k);
  std::cout << "    first contact A/B at " << td.first_contact_s[0] * 1e3 << " / " << td.first_contact_s[1] * 1e3
            << " ms at " << impact_speed * 1e3 << " mm/s; max radial " << td.max_radial_displacement_m[0] / x0 << " / "
            << td.max_radial_displacement_m[1] / x0 << " x0 (clearance " << c / x0 << " x0, undamped impact bound "
            << (c + impact_bound) / x0 << " x0); resting penetration " << td.penetration_m[0] * 1e6 << " / "
            << td.penetration_m[1] * 1e6 << " um, expected " << resting * 1e6 << " um\n";
  for (int b = 0; b < 2; ++b) {
    EXPECT_TRUE(td.touched[b]);
    EXPECT_TRUE(td.in_contact[b]) << "resting on the retainer at the end";
    EXPECT_GT(td.first_contact_s[b], 0.0);
    EXPECT_LT(td.first_contact_s[b], 0.02) << "falls within 20 ms (gravity and the magnets' negative stiffness)";
    EXPECT_LT(td.max_radial_displacement_m[b], c + impact_bound) << "bounded by the clearance + impact penetration";
    EXPECT_GT(td.max_radial_displacement_m[b], c + resting) << "the impact overshoots the resting penetration";
    EXPECT_NEAR(td.penetration_m[b], resting, 0.1 * resting);
  }
  EXPECT_LT(plant.bearing_displacement_m()[1], -c) << "down, along -y";
  EXPECT_LT(std::abs(plant.bearing_displacement_m()[0]), 1e-3 * c) << "no sideways motion";
  EXPECT_FALSE(plant.force_field_clamped());
}

TEST(Touchdown, DisturbanceAtBearingAWithoutCurrent) {
  const auto& m = amb_test::model();
  PlantOptions o = amb_test::quiet_options();
  Plant plant(m, o);
  plant.set_disturbance_n(200.0, 0.0);
  for (int k = 0; k < 10000; ++k) plant.step();
  const auto& td = plant.touchdown();
  std::cout << "    disturbance 200 N at A.x, no current: first contact A at " << td.first_contact_s[0] * 1e3
            << " ms, A.x = " << plant.bearing_displacement_m()[0] / m.air_gap_m << " x0\n";
  EXPECT_TRUE(td.touched[0]);
  EXPECT_GT(plant.bearing_displacement_m()[0], o.touchdown_clearance_m);
  EXPECT_LT(td.max_radial_displacement_m[0], o.touchdown_clearance_m + 0.2 * m.air_gap_m);
  EXPECT_LT(td.max_radial_displacement_m[1], o.touchdown_clearance_m + 0.2 * m.air_gap_m);
  EXPECT_LT(std::abs(plant.bearing_displacement_m()[1]), 1e-3 * o.touchdown_clearance_m) << "no motion in y";

  // The transition method steps by RK4 while a retainer can be touched: the same impact.
  o.step_method = amb::plant::StepMethod::kTransition;
  Plant cheap(m, o);
  cheap.set_disturbance_n(200.0, 0.0);
  for (int k = 0; k < 10000; ++k) cheap.step();
  const auto& tc = cheap.touchdown();
  std::cout << "    transition method: first contact A at " << tc.first_contact_s[0] * 1e3 << " ms (rk4 "
            << td.first_contact_s[0] * 1e3 << "), max radial " << tc.max_radial_displacement_m[0] * 1e6 << " um (rk4 "
            << td.max_radial_displacement_m[0] * 1e6 << "), " << cheap.rk4_fallback_steps() << " of 10000 steps by RK4\n";
  EXPECT_TRUE(tc.touched[0]);
  EXPECT_GT(cheap.rk4_fallback_steps(), 0u);
  EXPECT_LT(cheap.rk4_fallback_steps(), 10000u);
  // Before the contact the two differ by the held residual only (second order, ~1e-7 of the
  // motion in tests/host_plant accuracy), so the contact starts in the same 5 us step.
  EXPECT_NEAR(tc.first_contact_s[0], td.first_contact_s[0], 0.5 * plant.step_s());
  EXPECT_NEAR(tc.max_radial_displacement_m[0], td.max_radial_displacement_m[0], 1e-3 * td.max_radial_displacement_m[0]);
  o.step_method = amb::plant::StepMethod::kRk4;

  // Without retainers the same rotor leaves the clearance (and the force field's grid).
  o.touchdown = false;
  Plant free_rotor(m, o);
  free_rotor.set_disturbance_n(200.0, 0.0);
  for (int k = 0; k < 10000 && std::abs(free_rotor.bearing_displacement_m()[0]) < m.air_gap_m; ++k) free_rotor.step();
  EXPECT_GT(std::abs(free_rotor.bearing_displacement_m()[0]), 0.9 * m.air_gap_m);
  EXPECT_TRUE(free_rotor.force_field_clamped());
  EXPECT_FALSE(free_rotor.touchdown().any());
}

// Amplitude and phase of the component at `hz` of a signal sampled every `dt` (least squares
// with a constant), and the fraction of the signal's variance it explains.
struct Tone {
  std::complex<double> phasor;
  double explained;
};
Tone fit_tone(const std::vector<double>& x, double dt, double hz) {
  Eigen::MatrixXd a(static_cast<Eigen::Index>(x.size()), 3);
  Eigen::VectorXd y(static_cast<Eigen::Index>(x.size()));
  for (size_t k = 0; k < x.size(); ++k) {
    const double t = k * dt;
    a(k, 0) = std::cos(2 * kPi * hz * t);
    a(k, 1) = std::sin(2 * kPi * hz * t);
    a(k, 2) = 1.0;
    y(k) = x[k];
  }
  const Eigen::Vector3d c = a.colPivHouseholderQr().solve(y);
  const double mean = y.mean();
  const double total = (y.array() - mean).square().sum();
  const double residual = (y - a * c).squaredNorm();
  return {{c(0), -c(1)}, 1.0 - residual / total};  // x ~ Re(phasor e^{j w t})
}

TEST(Unbalance, ResponseAtTheSensorsIsPeriodicAtOmega) {
  const auto& m = amb_test::model();
  PlantOptions o = amb_test::quiet_options();
  o.unbalance = m.defaults.unbalance;
  ASSERT_FALSE(o.unbalance.empty());
  o.speed_rpm = 4500.0;  // 75 Hz: between the closed-loop rigid modes and the first bending mode
  Plant plant(m, o);
  amb_test::PdController pd(m);
  const int per_sample = static_cast<int>(std::lround(m.ts_s / plant.step_s()));
  std::vector<double> xa, ya;
  const int samples = static_cast<int>(0.3 / m.ts_s);
  for (int n = 0; n < samples; ++n) {
    plant.set_current_reference_a(pd.update(plant.sensor_displacement_m()));
    for (int k = 0; k < per_sample; ++k) plant.step();
    if (n * m.ts_s >= 0.1) {  // after the start transient
      xa.push_back(plant.sensor_displacement_m()[0]);
      ya.push_back(plant.sensor_displacement_m()[1]);
    }
  }
  ASSERT_FALSE(plant.touchdown().any());
  const double omega_hz = o.speed_rpm / 60.0;
  const Tone tx = fit_tone(xa, m.ts_s, omega_hz), ty = fit_tone(ya, m.ts_s, omega_hz);
  // The strongest frequency of the response, scanned 5 Hz ... 1 kHz.
  double best_hz = 0.0, best = 0.0;
  for (double hz = 5.0; hz <= 1000.0; hz += 0.5) {
    const double amp = std::abs(fit_tone(xa, m.ts_s, hz).phasor);
    if (amp > best) { best = amp; best_hz = hz; }
  }
  const double lag_deg = std::arg(ty.phasor / tx.phasor) * 180.0 / kPi;
  std::cout << "    Omega = " << omega_hz << " Hz: strongest response at " << best_hz << " Hz, amplitude "
            << std::abs(tx.phasor) * 1e6 << " um; variance explained by Omega: x " << tx.explained * 100 << " %, y "
            << ty.explained * 100 << " %; y lags x by " << -lag_deg << " deg (forward whirl: 90)\n";
  EXPECT_NEAR(best_hz, omega_hz, 1.0);
  EXPECT_GT(tx.explained, 0.99);
  EXPECT_GT(ty.explained, 0.99);
  EXPECT_NEAR(std::abs(ty.phasor) / std::abs(tx.phasor), 1.0, 0.05) << "circular orbit of a symmetric rotor";
  EXPECT_NEAR(lag_deg, -90.0, 5.0) << "the rotor spins from +x toward +y";
  // Force scale: the unbalance force U Omega^2 drives a response of the right order.
  double u = 0.0;
  for (const auto& e : o.unbalance) u += e.mass_eccentricity_kg_m;
  const double force = u * std::pow(2 * kPi * omega_hz, 2);
  EXPECT_GT(std::abs(tx.phasor), 0.1 * force / (2.0 * m.position_stiffness) / 2.0);
}

TEST(Gravity, FreeFallOfTheRigidRotorWithoutMagnets) {
  amb::plant::PlantModel m = amb_test::model();
  m.position_stiffness = 0.0;  // no negative stiffness: a free body in the linear-force option
  PlantOptions o = amb_test::quiet_options();
  o.gravity = true;
  o.linear_forces = true;
  o.touchdown = false;
  Plant plant(m, o);
  for (int k = 0; k < 1000; ++k) plant.step();
  const double t = plant.time_s();
  const double expected = -0.5 * o.gravity_m_s2 * t * t;
  std::cout << "    free fall after " << t * 1e3 << " ms: bearing A y " << plant.bearing_displacement_m()[1] * 1e6
            << " um (g t^2 / 2 = " << -expected * 1e6 << " um)\n";
  for (int a = 1; a < 4; a += 2) EXPECT_NEAR(plant.bearing_displacement_m()[a], expected, 1e-6 * std::abs(expected));
  for (int s = 1; s < 4; s += 2) EXPECT_NEAR(plant.sensor_station_displacement_m()[s], expected, 1e-6 * std::abs(expected));
  for (int a = 0; a < 4; a += 2) EXPECT_EQ(plant.bearing_displacement_m()[a], 0.0);
}

// Gyroscopic coupling at speed: a free rotor (magnets' stiffness removed, linear-force option)
// spinning at Omega and kicked at bearing A nutates at Omega Ip / Id in the direction of the spin
// (+x toward +y), with the paper's Ip = 0.06 kg m^2 and Id = 7.24 kg m^2 (section III).
TEST(Gyroscopics, SpinningFreeRotorNutatesForwardAtOmegaIpOverId) {
  amb::plant::PlantModel m = amb_test::model();
  m.position_stiffness = 0.0;
  PlantOptions o = amb_test::quiet_options();
  o.linear_forces = true;
  o.touchdown = false;
  o.speed_rpm = 30000.0;
  Plant plant(m, o);
  plant.set_disturbance_n(100.0, 0.0);
  plant.step();
  plant.set_disturbance_n(0.0, 0.0);
  // Heading of the tilt rate (B minus A) unwrapped over 0.3 s; its slope is the nutation rate.
  double previous_dx = 0.0, previous_dy = 0.0, heading = 0.0, last = 0.0;
  std::vector<double> t, angle;
  for (int k = 0; k < 60000; ++k) {
    plant.step();
    const auto& b = plant.bearing_displacement_m();
    const double dx = b[2] - b[0], dy = b[3] - b[1];
    const double a = std::atan2(dy - previous_dy, dx - previous_dx);
    previous_dx = dx;
    previous_dy = dy;
    if (k == 0) { last = a; heading = a; continue; }
    double d = a - last;
    d -= 2 * kPi * std::round(d / (2 * kPi));
    heading += d;
    last = a;
    if (k % 10 == 0) { t.push_back(plant.time_s()); angle.push_back(heading); }
  }
  const double n = static_cast<double>(t.size());
  double st = 0, sa = 0, stt = 0, sta = 0;
  for (size_t k = 0; k < t.size(); ++k) { st += t[k]; sa += angle[k]; stt += t[k] * t[k]; sta += t[k] * angle[k]; }
  const double rate_hz = (n * sta - st * sa) / (n * stt - st * st) / (2 * kPi);
  const double expected_hz = o.speed_rpm / 60.0 * 0.06 / 7.24;
  std::cout << "    nutation at " << o.speed_rpm << " rpm: " << rate_hz << " Hz (Omega Ip/Id = " << expected_hz
            << " Hz with the paper's Ip, Id; " << (rate_hz / expected_hz - 1) * 100 << " %), positive = forward\n";
  EXPECT_NEAR(rate_hz / expected_hz, 1.0, 0.03);
}

// The sensor filter is a Butterworth low-pass: |H(j w)|^2 = 1 / (1 + (w / wc)^(2 n)), stable.
TEST(SensorFilter, ButterworthMagnitudeOfEveryOrder) {
  const double wc = 2 * kPi * 5000.0;
  for (int order = 1; order <= 8; ++order) {
    const auto f = amb::plant::butterworth_lowpass(order, wc);
    EXPECT_LT(f.a.eigenvalues().real().maxCoeff(), 0.0);
    for (double ratio : {0.0, 0.1, 0.5, 1.0, 2.0, 4.0}) {
      const std::complex<double> s(0.0, ratio * wc);
      const Eigen::MatrixXcd m = s * Eigen::MatrixXcd::Identity(order, order) - f.a.cast<std::complex<double>>();
      const std::complex<double> h =
          (f.c.cast<std::complex<double>>() * m.partialPivLu().solve(f.b.cast<std::complex<double>>()))(0, 0);
      EXPECT_NEAR(std::abs(h), 1.0 / std::sqrt(1.0 + std::pow(ratio, 2.0 * order)), 1e-9)
          << "order " << order << " at " << ratio << " wc";
    }
  }
  EXPECT_THROW(amb::plant::butterworth_lowpass(0, wc), std::invalid_argument);
}

TEST(LockStep, AdvanceToClockNeverPassesTheBench) {
  Plant plant(amb_test::model(), amb_test::quiet_options());
  const uint64_t step = static_cast<uint64_t>(plant.step_clocks());
  int taken = 0;
  for (uint64_t clock = 0; clock <= 10 * step + 7; ++clock) {
    taken += plant.advance_to_clock(clock);
    ASSERT_LE(plant.clock(), clock);
    ASSERT_GT(plant.clock() + step, clock);
  }
  EXPECT_EQ(taken, 10);
  EXPECT_EQ(plant.steps(), 10u);
}

TEST(Readouts, PlacementWeightingFactorsAndTime) {
  const auto& m = amb_test::model();
  Plant plant(m, amb_test::quiet_options());
  const double x0 = m.position_base_m;
  const Axes target{0.2 * x0, -0.1 * x0, -0.3 * x0, 0.4 * x0};
  plant.place_rotor_m(target);
  for (int a = 0; a < 4; ++a) {
    EXPECT_NEAR(plant.bearing_displacement_m()[a], target[a], 1e-15);
    EXPECT_NEAR(plant.bearing_displacement_pu()[a], target[a] / x0, 1e-12);
    EXPECT_NEAR(plant.sensor_displacement_m()[a], plant.sensor_station_displacement_m()[a], 1e-15) << "filter settled";
  }
  for (double w : plant.modal_weighting_factors_m('x')) EXPECT_EQ(w, 0.0) << "rigid placement only";
  // A bending-mode coordinate is read back as its weighting factor.
  for (int n = 1; n <= 4; ++n) {
    EXPECT_GE(plant.flexible_mode_index('x', n), 0);
    EXPECT_EQ(m.mode_kind[plant.flexible_mode_index('y', n)], "flexible");
    EXPECT_EQ(m.mode_plane[plant.flexible_mode_index('y', n)], "y");
  }
  EXPECT_EQ(plant.flexible_mode_index('x', 7), -1);
  plant.set_disturbance_n(100.0, 0.0);
  for (int k = 0; k < 20; ++k) plant.step();
  const auto w = plant.modal_weighting_factors_pu('x');
  EXPECT_DOUBLE_EQ(w[0], plant.modal_coordinates()(plant.flexible_mode_index('x', 1)) / x0);
  EXPECT_NE(w[0], 0.0) << "the disturbance excites bending mode 1";
  EXPECT_EQ(plant.clock(), 20u * static_cast<uint64_t>(plant.step_clocks()));
  EXPECT_DOUBLE_EQ(plant.time_s(), 20.0 * plant.step_clocks() / m.clock_hz);
}

}  // namespace

// The coil currents read alone (no force evaluation) are the very values the full read-out gives.
TEST(Readouts, CurrentsAloneEqualTheFullReadout) {
  PlantOptions o = amb_test::quiet_options();
  Plant a(amb_test::model(), o), b(amb_test::model(), o);
  const amb::plant::Axes ref{1.0, -0.5, 0.25, 0.75};
  a.set_current_reference_a(ref);
  b.set_current_reference_a(ref);
  for (int k = 0; k < 20; ++k) {
    a.step();
    b.step();
    const amb::plant::Axes alone = a.coil_current_a();
    (void)b.bearing_force_n();
    EXPECT_EQ(alone, b.coil_current_a()) << "step " << k;
    EXPECT_EQ(a.bearing_force_n(), b.bearing_force_n());
  }
  EXPECT_NE(a.coil_current_a()[0], 0.0);
}
