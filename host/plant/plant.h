// The nonlinear flexible-rotor plant: the physical half of the HIL bench (docs/architecture.md, "The parts").
//
//   DAC words (Q22 pu) -> DAC quantisation, amplifier limit -> modulation delay (whole steps) ->
//   closed current loops (3), one per bearing axis -> coil currents i_m ->
//   bearing forces F(i_m, x_b) from the force field (or the linearisation (2) as an option)
//   + touchdown contact + process noise + disturbance (bearing A) -> modal rotor (8) at speed
//   Omega with gyroscopic coupling, modal damping, unbalance, gravity (option) ->
//   sensor displacements -> sensor filter -> + measurement noise -> ADC -> ADC words (Q22 pu).
//
// Integration (PlantOptions::step_method, config/bench_plant.toml integration.method), a fixed
// step of a whole number of 10 ns clocks; the inputs (DAC words, disturbance, speed, process
// noise) are held over a step, the unbalance force rotates within it.
// * rk4 (default): classical fourth-order Runge-Kutta on the whole nonlinear state (current loops,
//   modal coordinates and velocities, sensor filters); four derivative evaluations, each with four
//   force-field lookups. tests/host_plant bounds its error against the exact ZOH solution of
//   plant.json's linear model and against a 20x finer step (both ~1e-9 of the response at the
//   default 5 us step; the gate is 1e-6, which a second-order method fails).
// * transition: x[n+1] = Phi x[n] + Gamma u[n], Phi = exp(A h) of the plant with the magnets
//   linearised (eq. (2): k_i i + k_x x inside A, with the loops, the modal rotor with damping and
//   the gyroscopic term at the current speed, and the sensor filters); the unbalance is the output
//   of an oscillator [cos, sin] of the rotor angle appended to A, so it is integrated exactly. u =
//   the delayed current reference, the held bearing forces (process noise and disturbance, held
//   anyway: exact) and gravity (constant: exact), and the force field's residual F(i, x) - (k_i i +
//   k_x x), the only approximation: held over the step at its value at the mid-step state that
//   the linear part predicts (with the last step's residual), so the method is of second order in
//   the residual and exact for linear_forces. One product with a precomputed [Phi Gamma] (and an
//   8-row one for the mid-step currents and displacements) and four lookups a step. Phi is
//   recomputed by set_speed_rpm (a cache by speed). While a touchdown bearing can reach its
//   retainer within the step (radial displacement + 2 |velocity| h beyond the clearance minus
//   0.1 %), the step is an RK4 step: the contact is stiff and switches on within a step, and
//   holding it would lose what rk4 resolves. tests/host_plant measures the method against the
//   exact ZOH (linear) and a fine RK4 reference (nonlinear); docs/speed.md has its cost.
// The step must suit RK4 either way (omega h <= 0.5 for the fastest dynamics).
// Modelling choices (the paper gives none of these): the modulation delay is a pure transport
// delay of the current reference ahead of the closed loop (3), a whole number of steps; the
// touchdown bearings are a radial spring-damper that only pushes, without friction (no
// backward whirl); the unbalance force is U Omega^2 rotating with the rotor angle (no term from
// angular acceleration when the speed changes); gravity acts through the rigid y modes (free-free
// modes are mass-orthogonal, so it excites no bending mode); process noise is a force on every
// bearing axis held over one sample period Ts, measurement noise a new sample every step.
//
// Axis order everywhere: bearing A x, bearing A y, bearing B x, bearing B y (DAC words, coil
// currents, bearing forces, bearing displacements) and sensor A x, A y, B x, B y (ADC words,
// sensor displacements). Signs: x and y of plant.json's modal shapes; a positive control current
// pulls toward +x / +y; the rotor spins from +x toward +y at Omega >= 0.
//
// step() allocates nothing; an RK4 step costs about a microsecond, a transition step about
// half of that (tests/host_plant prints both).
#pragma once

#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "plant/block_product.h"
#include "plant/converter.h"
#include "plant/force_field.h"
#include "plant/model.h"
#include "plant/noise.h"
#include "plant/touchdown.h"

namespace amb::plant {

using Axes = std::array<double, kAxes>;
using Words = std::array<int32_t, kAxes>;

// Dynamics that run outside this class (the HDL plant emulator in the loop, bench/emulator_loop.h):
// with Plant::use_external, step() takes the step's read-outs from it instead of integrating, and
// the inputs that are not the controller's (disturbance, speed) are passed on to it.
struct ExternalReadout {
  std::array<double, 4> sensor_m{}, measured_m{}, bearing_m{}, coil_current_a{};
  std::array<int32_t, 4> adc_words{};
  std::vector<double> modal_m;   // modal coordinates (m), the plant's modes in order
};
class ExternalDynamics {
 public:
  virtual ~ExternalDynamics() = default;
  virtual void step(ExternalReadout& out) = 0;   // one step of the plant's step_clocks
  virtual void set_disturbance_n(double force_x_n, double force_y_n) = 0;
  virtual void set_speed_rpm(double speed_rpm) = 0;
};

class Plant {
 public:
  // Throws std::invalid_argument (one line naming the option) when the options do not fit the model.
  Plant(const PlantModel& model, const PlantOptions& options);
  explicit Plant(const PlantModel& model) : Plant(model, model.defaults) {}

  // Advance one integration step (options.step_clocks clocks).
  void step();
  // Lock-step helper: take every whole step that ends at or before FPGA clock `clock` (the plant's
  // clock() never passes it); returns the number of steps taken. Call it on every bench clock.
  int advance_to_clock(uint64_t clock) {
    int taken = 0;
    while (this->clock() + static_cast<uint64_t>(options_.step_clocks) <= clock) {
      step();
      ++taken;
    }
    return taken;
  }
  // Back to t = 0: rotor centred at rest, currents zero, noise re-seeded (same bits again).
  void reset();
  // From now on the dynamics are `external`'s (not owned; null: this class's own again). The
  // read-outs below are then the external plant's; the bearing forces are the force field's at its
  // coil currents and bearing displacements; there is no touchdown contact.
  void use_external(ExternalDynamics* external) { external_ = external; }
  bool external() const { return external_ != nullptr; }

  // ---- inputs (held until changed; take effect at the next step)
  // DAC: the controller's 24-bit Q22 words in pu of the maximum control current (the low 24 bits
  // are used, two's complement, so a port's unsigned word or a signed value both work), quantised
  // to the DAC resolution and clipped to its range (the amplifiers' current limit).
  void set_current_reference_words(const Words& words);
  // The same in amperes without the DAC quantisation (still clipped), for a float reference controller.
  void set_current_reference_a(const Axes& current_a);
  // A current added to the DAC's at the amplifiers' input (the summing point of a commissioning
  // measurement, bench/sweep.h), in amperes, held until changed; the sum is clipped to the
  // amplifiers' range. Until the first call the DAC's current goes in alone, untouched. With
  // use_external (the HDL emulator) the emulator does the sum (its excitation port) and this
  // records it: the sum saturated at the DAC's codes, as the emulator saturates it.
  void set_current_excitation_a(const Axes& excitation_a);
  void set_disturbance_n(double force_x_n, double force_y_n);  // at bearing A
  void set_speed_rpm(double speed_rpm);
  // Put the rotor at rest at the given bearing displacements (m, bearing axis order) by its rigid
  // modes only (flexible modes and velocities zero, filters settled), e.g. resting on the retainers.
  void place_rotor_m(const Axes& bearing_displacement_m);

  // ---- ADC: 4 x Q22 words (pu of the air gap, signed) at the sensors after filter, noise and
  // quantisation, as of the end of the last step.
  const Words& adc_words() const { return adc_words_; }

  // ---- physical read-outs (end of the last step)
  double time_s() const { return static_cast<double>(clock()) / clock_hz_; }
  uint64_t clock() const { return steps_ * static_cast<uint64_t>(options_.step_clocks); }
  uint64_t steps() const { return steps_; }
  int step_clocks() const { return options_.step_clocks; }
  double step_s() const { return step_s_; }
  double speed_rpm() const { return speed_rpm_; }
  const PlantOptions& options() const { return options_; }

  const Axes& sensor_displacement_m() const { return sensor_m_; }      // after the filter, noise-free
  Axes sensor_displacement_pu() const { return scaled(sensor_m_, 1.0 / position_base_m_); }
  const Axes& measured_displacement_m() const { return measured_m_; }  // + measurement noise, before the ADC
  const Axes& sensor_station_displacement_m() const { return sensor_station_m_; }  // rotor at the sensors, unfiltered
  const Axes& bearing_displacement_m() const { return bearing_m_; }
  Axes bearing_displacement_pu() const { return scaled(bearing_m_, 1.0 / position_base_m_); }
  const Axes& current_reference_a() const { return reference_a_; }     // after the DAC (+ excitation), before the delay
  const Axes& dac_current_a() const { return dac_a_; }                 // the DAC's current alone
  const Axes& current_excitation_a() const { return excitation_a_; }
  // control current i_m (bias excluded), magnetic force and touchdown force of each bearing axis
  const Axes& coil_current_a() const { ensure_currents(); return coil_current_a_; }
  const Axes& bearing_force_n() const { ensure_readouts(); return magnetic_force_n_; }
  const Axes& contact_force_n() const { ensure_readouts(); return contact_force_n_; }
  const TouchdownState& touchdown() const { return touchdown_.state(); }
  // Transition method: steps taken by RK4 because a touchdown bearing could be in contact.
  uint64_t rk4_fallback_steps() const { return rk4_fallback_steps_; }
  // Transition method at the present speed: independent blocks of [Phi Gamma] and multiplications
  // a step takes in its two products (0 for rk4).
  int transition_blocks() const { return transition_ < 0 ? 0 : transitions_[static_cast<size_t>(transition_)].step.blocks(); }
  long transition_multiplications() const {
    if (transition_ < 0) return 0;
    const Transition& t = transitions_[static_cast<size_t>(transition_)];
    return t.step.entries() + t.mid.entries();
  }
  // True once any force-field lookup fell outside the table's grid (and was clamped onto it).
  bool force_field_clamped() const { return field_clamped_; }

  int n_modes() const { return nm_; }
  Eigen::Map<const Eigen::VectorXd> modal_coordinates() const {  // m
    return Eigen::Map<const Eigen::VectorXd>(x_.data() + off_p_, nm_);
  }
  Eigen::Map<const Eigen::VectorXd> modal_velocities() const {  // m/s
    return Eigen::Map<const Eigen::VectorXd>(x_.data() + off_dp_, nm_);
  }
  // Modal weighting factors of every flexible (bending) mode of a plane ('x' or 'y'), as in the
  // paper's Figs. 5-7: the modal coordinate, i.e. the mode's largest deformation (shapes are scaled
  // to max 1), in m and in pu of the air gap; element n-1 is bending mode n, one element per
  // flexible mode the model has in that plane (empty for another plane).
  Eigen::VectorXd bending_mode_weighting_m(char plane) const;
  Eigen::VectorXd bending_mode_weighting_pu(char plane) const;
  // Bending modes 1-4 of the above (the LCM message's fixed four); NaN where the model has fewer.
  std::array<double, 4> modal_weighting_factors_m(char plane = 'x') const;
  std::array<double, 4> modal_weighting_factors_pu(char plane = 'x') const;
  // Index into modal_coordinates() of flexible mode n (1-based) of a plane, -1 if absent.
  int flexible_mode_index(char plane, int n) const;

 private:
  struct Outputs {
    Axes coil_current_a, magnetic_force_n, contact_force_n;
  };

  // Coil currents and bearing forces at state x; `total` = all forces on each bearing axis.
  void bearing_forces(const Eigen::VectorXd& x, Outputs& out, Eigen::Matrix<double, kAxes, 1>& total) const;
  // The force read-outs are computed on the first request after a step (saves a fifth force
  // evaluation per step when nobody reads them).
  void ensure_readouts() const;
  // The coil currents alone (no force evaluation: the bench's metrics read them every step).
  void ensure_currents() const;
  // dx/dt at state x at RK4 stage time 0 (start), 1 (middle) or 2 (end) of the current step.
  void derivative(const Eigen::VectorXd& x, int stage, Eigen::VectorXd& dx);
  void rk4_step();
  // The transition step; false (nothing done) when a touchdown bearing may touch within the step.
  bool transition_step();
  // The transition matrices of speed omega_ (from the cache, computed on a miss).
  void init_rotor(const PlantModel& model);
  void check_step(const PlantModel& model) const;
  void init_transition();
  void select_transition();
  void update_outputs();
  void sample_adc();
  static Axes scaled(const Axes& a, double k) { return {a[0] * k, a[1] * k, a[2] * k, a[3] * k}; }
  double clip_current(double amps) const;

  PlantOptions options_;
  double position_base_m_, current_base_a_, force_base_n_, clock_hz_, ts_s_, step_s_;
  int nl_, nm_, nf_, n_;              // states: per loop axis, modes, per filter axis, total
  int off_p_, off_dp_, off_f_;        // offsets in the state vector (loops start at 0)
  Eigen::MatrixXd loop_a_, filt_a_;
  Eigen::VectorXd loop_b_, filt_b_, filt_steady_;
  Eigen::RowVectorXd loop_c_, filt_c_;
  double loop_d_;
  Eigen::MatrixXd minv_kc_;                                  // [M^-1 K, M^-1 (C + Omega G)] on [p; dp]
  Eigen::MatrixXd minv_c_, minv_g_;                          // M^-1 C, M^-1 G
  Eigen::Matrix<double, Eigen::Dynamic, kAxes> minv_bearing_;  // M^-1 Phi_b^T
  Eigen::MatrixXd minv_unbalance_;                           // M^-1 Phi_u^T, two columns per entry
  Eigen::Matrix<double, kAxes, Eigen::Dynamic> bearing_shapes_, sensor_shapes_;
  Eigen::Matrix<double, Eigen::Dynamic, kAxes, Eigen::RowMajor> bearing_shapes_t_;  // Phi_b^T, row per mode
  Eigen::MatrixXd rigid_placement_;                          // bearing displacement -> rigid modal coordinates
  Eigen::VectorXd gravity_accel_;                            // modal acceleration of gravity
  std::vector<double> unbalance_u_, unbalance_cos_, unbalance_sin_;  // kg m, cos/sin of the phase per entry
  std::array<double, 3> stage_cos_{}, stage_sin_{};          // rotor angle at the step's start, middle, end
  ForceField field_;
  double current_stiffness_, position_stiffness_;
  Converter adc_, dac_;
  std::vector<int> flexible_x_, flexible_y_;  // mode indices of each plane's flexible modes, in order

  // A matrix product y = A z split into the independent blocks of A's exact zeros (rows that share
  // no column; at Omega = 0 the x and y planes), each a small dense product over gathered columns.
  struct Transition {
    double omega = 0.0;
    BlockProduct step;  // n x nz: [Phi Gamma] over one step
    BlockProduct mid;   // 8 x nz: coil currents (4) and bearing displacements (4) at mid-step
  };
  std::vector<Transition> transitions_;  // cache by speed (set_speed_rpm)
  int transition_ = -1;                  // index into transitions_ of omega_
  Eigen::MatrixXd linear_a_;             // nz x nz continuous matrix at omega = 0 (the omega terms added per speed)
  Eigen::VectorXd z_, mid_;
  int off_osc_ = 0, off_u_ = 0, nz_ = 0;
  Axes residual_n_{};                    // the last transition step's held force-field residual
  uint64_t rk4_fallback_steps_ = 0;

  // state
  Eigen::VectorXd x_, k1_, k2_, k3_, k4_, stage_;
  Eigen::VectorXd unbalance_force_;  // scratch, 2 per entry
  uint64_t steps_ = 0;
  double speed_rpm_ = 0.0, omega_ = 0.0, angle_ = 0.0;  // rotor angle at the start of the step
  Axes reference_a_{}, effective_reference_a_{}, process_force_n_{};
  Axes dac_a_{}, excitation_a_{};  // reference_a_ = dac_a_ (+ excitation_a_ once excited_)
  bool excited_ = false;
  void update_reference();
  std::vector<Axes> delay_line_;
  size_t delay_pos_ = 0;
  int noise_hold_steps_ = 1;
  double disturbance_x_n_ = 0.0, disturbance_y_n_ = 0.0;
  NormalSource process_noise_, measurement_noise_;

  // outputs
  Words adc_words_{};
  Axes sensor_m_{}, measured_m_{}, sensor_station_m_{}, bearing_m_{};
  mutable Axes coil_current_a_{}, magnetic_force_n_{}, contact_force_n_{};
  mutable bool readouts_valid_ = false, currents_valid_ = false;
  Touchdown touchdown_;
  mutable bool field_clamped_ = false;
  ExternalDynamics* external_ = nullptr;
  ExternalReadout external_out_;
  void external_step();
};

}  // namespace amb::plant
