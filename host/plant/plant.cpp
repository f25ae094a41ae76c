#include "plant/plant.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "golden/fixed_point.h"
#include "plant/option_error.h"
#include "plant/sensor_filter.h"

namespace amb::plant {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
// RK4 is stable up to |lambda h| = 2.83 on the imaginary axis, but accurate only well below it:
// its relative error per step is ~|lambda h|^5 / 120, 2.6e-4 at 0.5 (the default step has 0.16).
constexpr double kRk4Limit = 0.5;

}  // namespace

Plant::Plant(const PlantModel& m, const PlantOptions& o)
    : options_(o),
      position_base_m_(m.position_base_m),
      current_base_a_(m.current_base_a),
      force_base_n_(m.force_base_n),
      clock_hz_(m.clock_hz),
      ts_s_(m.ts_s),
      field_(m.force_field),
      current_stiffness_(m.current_stiffness),
      position_stiffness_(m.position_stiffness) {
  // ---- options
  if (o.step_clocks < 1) bad_option("step_clocks", "must be >= 1, got " + std::to_string(o.step_clocks));
  adc_ = Converter("adc", o.adc_bits, o.adc_range_pu);
  dac_ = Converter("dac", o.dac_bits, o.dac_range_pu);
  if (!(o.process_force_std_n >= 0.0) || !std::isfinite(o.process_force_std_n))
    bad_option("process_force_std_n", "must be finite and >= 0, got " + option_value(o.process_force_std_n));
  if (!(o.measurement_std_m >= 0.0) || !std::isfinite(o.measurement_std_m))
    bad_option("measurement_std_m", "must be finite and >= 0, got " + option_value(o.measurement_std_m));
  touchdown_ = Touchdown(o, m.air_gap_m);
  if (!(o.gravity_m_s2 >= 0.0) || !std::isfinite(o.gravity_m_s2)) bad_option("gravity_m_s2", "must be finite and >= 0");
  if (!std::isfinite(o.speed_rpm)) bad_option("speed_rpm", "must be finite");
  if (o.unbalance.size() > 4) bad_option("unbalance", "at most 4 entries, got " + std::to_string(o.unbalance.size()));

  step_s_ = o.step_clocks / clock_hz_;
  nl_ = static_cast<int>(m.loop_a.rows());
  nm_ = m.n_modes;
  nf_ = m.filter_order;
  off_p_ = kAxes * nl_;
  off_dp_ = off_p_ + nm_;
  off_f_ = off_dp_ + nm_;
  n_ = off_f_ + kAxes * nf_;

  // ---- current loop (3), one axis; sensor filter, one axis
  loop_a_ = m.loop_a;
  loop_b_ = m.loop_b.col(0);
  loop_c_ = m.loop_c.row(0);
  loop_d_ = m.loop_d(0, 0);
  const LowPass filter = butterworth_lowpass(nf_, kTwoPi * m.filter_cutoff_hz);
  filt_a_ = filter.a;
  filt_b_ = filter.b;
  filt_c_ = filter.c;
  filt_steady_ = -filt_a_.partialPivLu().solve(filt_b_);

  init_rotor(m);
  check_step(m);

  // ---- modulation delay: a whole number of steps
  int delay_steps = 0;
  if (o.modulation_delay) {
    const double steps = m.modulation_delay_s / step_s_;
    if (std::abs(steps - std::round(steps)) > 1e-6)
      bad_option("step_clocks", "the modulation delay " + option_value(m.modulation_delay_s * 1e6) + " us is " + option_value(steps) +
                                    " steps, not a whole number; choose a step that divides it");
    delay_steps = static_cast<int>(std::round(steps));
  }
  delay_line_.assign(static_cast<size_t>(delay_steps) + 1, Axes{});
  noise_hold_steps_ = std::max(1, static_cast<int>(std::lround(ts_s_ / step_s_)));

  x_ = Eigen::VectorXd::Zero(n_);
  k1_ = k2_ = k3_ = k4_ = stage_ = x_;

  if (o.step_method == StepMethod::kTransition) init_transition();
  reset();
}

// The modal rotor (8), M p'' + (C + Omega G) p' + K p = Phi^T F, as the derivative uses it (mass
// matrix solved in), the unbalance entries, the rigid modes' bearing placement and gravity.
void Plant::init_rotor(const PlantModel& m) {
  const Eigen::LDLT<Eigen::MatrixXd> mass(m.mass);
  minv_kc_ = Eigen::MatrixXd::Zero(nm_, 2 * nm_);
  minv_kc_.leftCols(nm_) = mass.solve(m.stiffness);
  minv_c_ = mass.solve(m.damping);
  minv_g_ = mass.solve(m.gyroscopic);
  bearing_shapes_ = m.bearing_shapes;
  bearing_shapes_t_ = m.bearing_shapes.transpose();
  sensor_shapes_ = m.sensor_shapes;
  minv_bearing_ = mass.solve(Eigen::MatrixXd(m.bearing_shapes.transpose()));
  minv_unbalance_ = Eigen::MatrixXd::Zero(nm_, 2 * static_cast<Eigen::Index>(options_.unbalance.size()));
  for (size_t e = 0; e < options_.unbalance.size(); ++e) {
    const Unbalance& u = options_.unbalance[e];
    const auto it = m.shapes.find(u.station);
    if (it == m.shapes.end()) bad_option("unbalance[" + std::to_string(e) + "].station", "unknown station \"" + u.station + "\"");
    if (!(u.mass_eccentricity_kg_m >= 0.0) || !std::isfinite(u.mass_eccentricity_kg_m) || !std::isfinite(u.phase_rad))
      bad_option("unbalance[" + std::to_string(e) + "]", "mass_eccentricity_kg_m must be finite and >= 0, phase finite");
    minv_unbalance_.middleCols(2 * static_cast<Eigen::Index>(e), 2) = mass.solve(Eigen::MatrixXd(it->second.transpose()));
    unbalance_u_.push_back(u.mass_eccentricity_kg_m);
    unbalance_cos_.push_back(std::cos(u.phase_rad));
    unbalance_sin_.push_back(std::sin(u.phase_rad));
  }
  unbalance_force_ = Eigen::VectorXd::Zero(minv_unbalance_.cols());

  // Rigid modes of each plane: bearing placement and gravity.
  std::vector<int> rigid_x, rigid_y;
  for (int k = 0; k < nm_; ++k) {
    const bool x_plane = m.mode_plane[static_cast<size_t>(k)] == "x";
    if (m.mode_kind[static_cast<size_t>(k)] == "rigid") {
      (x_plane ? rigid_x : rigid_y).push_back(k);
    } else {
      (x_plane ? flexible_x_ : flexible_y_).push_back(k);
    }
  }
  rigid_placement_ = Eigen::MatrixXd::Zero(nm_, kAxes);
  if (rigid_x.size() == 2 && rigid_y.size() == 2) {
    // Bearing axes A.x, B.x (rows 0, 2) from the x rigid modes; A.y, B.y (rows 1, 3) from the y ones.
    for (int plane = 0; plane < 2; ++plane) {
      const std::vector<int>& modes = plane == 0 ? rigid_x : rigid_y;
      Eigen::Matrix2d phi;
      for (int r = 0; r < 2; ++r)
        for (int c = 0; c < 2; ++c) phi(r, c) = bearing_shapes_(2 * r + plane, modes[static_cast<size_t>(c)]);
      const Eigen::Matrix2d inv = phi.inverse();
      for (int r = 0; r < 2; ++r)
        for (int c = 0; c < 2; ++c) rigid_placement_(modes[static_cast<size_t>(r)], 2 * c + plane) = inv(r, c);
    }
  }
  gravity_accel_ = Eigen::VectorXd::Zero(nm_);
  if (options_.gravity) {
    // A uniform translation in y lies in the span of the y rigid modes (free-free modes are
    // M-orthogonal, so gravity excites no flexible mode): solve at the four stations.
    if (rigid_y.empty()) bad_option("gravity", "the model has no rigid y modes to carry the weight");
    Eigen::MatrixXd phi(4, static_cast<Eigen::Index>(rigid_y.size()));
    int row = 0;
    for (const char* station : kStations) {
      for (size_t c = 0; c < rigid_y.size(); ++c) phi(row, static_cast<Eigen::Index>(c)) = m.shapes.at(station)(1, rigid_y[c]);
      ++row;
    }
    const Eigen::VectorXd ones = Eigen::VectorXd::Ones(4);
    const Eigen::VectorXd a = phi.colPivHouseholderQr().solve(ones);
    if ((phi * a - ones).cwiseAbs().maxCoeff() > 1e-6)
      bad_option("gravity", "the rigid y modes do not represent a uniform translation at the stations");
    for (size_t c = 0; c < rigid_y.size(); ++c) gravity_accel_(rigid_y[c]) = -options_.gravity_m_s2 * a(static_cast<Eigen::Index>(c));
  }
}

// The step must suit RK4: the fastest mode with the contact and magnet stiffness, the sensor
// filter and the current loop against kRk4Limit.
void Plant::check_step(const PlantModel& m) const {
  const double contact = (options_.touchdown ? options_.touchdown_stiffness_n_per_m : 0.0) + std::abs(position_stiffness_);
  Eigen::MatrixXd k_aug = m.stiffness + contact * (m.bearing_shapes.transpose() * m.bearing_shapes);
  k_aug = 0.5 * (k_aug + k_aug.transpose()).eval();
  const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> modes(k_aug, m.mass, Eigen::EigenvaluesOnly);
  double w_max = std::sqrt(modes.eigenvalues().cwiseAbs().maxCoeff());
  w_max = std::max(w_max, kTwoPi * m.filter_cutoff_hz);
  w_max = std::max(w_max, loop_a_.eigenvalues().cwiseAbs().maxCoeff());
  if (w_max * step_s_ > kRk4Limit) {
    const int most = static_cast<int>(std::floor(kRk4Limit / w_max * clock_hz_));
    bad_option("step_clocks", std::to_string(options_.step_clocks) + " clocks (" + option_value(step_s_ * 1e6) +
                                  " us) is too long for an accurate RK4 step with the fastest dynamics (" +
                                  option_value(w_max / kTwoPi) + " Hz, omega h <= " + option_value(kRk4Limit) + "); use at most " + std::to_string(most) + " clocks");
  }
}

void Plant::reset() {
  x_.setZero();
  steps_ = 0;
  angle_ = 0.0;
  reference_a_ = effective_reference_a_ = process_force_n_ = dac_a_ = excitation_a_ = Axes{};
  excited_ = false;
  std::fill(delay_line_.begin(), delay_line_.end(), Axes{});
  delay_pos_ = 0;
  disturbance_x_n_ = disturbance_y_n_ = 0.0;
  process_noise_.reseed(mix_seed(options_.seed ^ 0x70726f63657373ULL));      // "process"
  measurement_noise_.reseed(mix_seed(options_.seed ^ 0x6d65617375726eULL));  // "measurn"
  touchdown_.reset();
  field_clamped_ = false;
  residual_n_ = Axes{};
  rk4_fallback_steps_ = 0;
  set_speed_rpm(options_.speed_rpm);
  update_outputs();
}

double Plant::clip_current(double amps) const {
  const double limit = options_.dac_range_pu * current_base_a_;
  return std::clamp(amps, -limit, limit);
}

void Plant::set_current_reference_words(const Words& words) {
  for (int a = 0; a < kAxes; ++a) {
    const int64_t value = fx::sign_extend(static_cast<uint32_t>(words[static_cast<size_t>(a)]), fx::kVariableBits);
    const double pu = fx::to_double(value);
    dac_a_[static_cast<size_t>(a)] = dac_.value_pu(dac_.code(pu)) * current_base_a_;
  }
  update_reference();
}

void Plant::set_current_reference_a(const Axes& current_a) {
  for (int a = 0; a < kAxes; ++a) {
    const double i = current_a[static_cast<size_t>(a)];
    if (!std::isfinite(i)) throw std::invalid_argument("Plant::set_current_reference_a: axis " + std::to_string(a) + " is not finite");
    dac_a_[static_cast<size_t>(a)] = clip_current(i);
  }
  update_reference();
}

void Plant::set_current_excitation_a(const Axes& excitation_a) {
  for (int a = 0; a < kAxes; ++a)
    if (!std::isfinite(excitation_a[static_cast<size_t>(a)]))
      throw std::invalid_argument("Plant::set_current_excitation_a: axis " + std::to_string(a) + " is not finite");
  excitation_a_ = excitation_a;
  excited_ = true;
  update_reference();
}

void Plant::update_reference() {
  if (!excited_) {
    reference_a_ = dac_a_;  // bit for bit the DAC's current, as before any excitation
    return;
  }
  const double lo = dac_.value_pu(-dac_.code_max() - 1) * current_base_a_, hi = dac_.value_pu(dac_.code_max()) * current_base_a_;
  for (size_t a = 0; a < kAxes; ++a) {
    const double sum = dac_a_[a] + excitation_a_[a];
    reference_a_[a] = external_ ? std::clamp(sum, lo, hi) : clip_current(sum);
  }
}

void Plant::set_disturbance_n(double force_x_n, double force_y_n) {
  if (!std::isfinite(force_x_n) || !std::isfinite(force_y_n))
    throw std::invalid_argument("Plant::set_disturbance_n: the force must be finite");
  disturbance_x_n_ = force_x_n;
  disturbance_y_n_ = force_y_n;
  if (external_) external_->set_disturbance_n(force_x_n, force_y_n);
}

void Plant::set_speed_rpm(double speed_rpm) {
  if (!std::isfinite(speed_rpm)) throw std::invalid_argument("Plant::set_speed_rpm: the speed must be finite");
  speed_rpm_ = speed_rpm;
  omega_ = kTwoPi * speed_rpm / 60.0;
  auto damping = minv_kc_.rightCols(nm_);
  damping = minv_c_;
  damping += omega_ * minv_g_;
  if (options_.step_method == StepMethod::kTransition) select_transition();
  if (external_) external_->set_speed_rpm(speed_rpm);
}

void Plant::place_rotor_m(const Axes& bearing_displacement_m) {
  if (rigid_placement_.isZero(0.0))
    throw std::logic_error("Plant::place_rotor_m: the model needs two rigid modes per plane");
  Eigen::Matrix<double, kAxes, 1> xb;
  for (int a = 0; a < kAxes; ++a) xb(a) = bearing_displacement_m[static_cast<size_t>(a)];
  x_.segment(off_p_, nm_) = rigid_placement_ * xb;
  x_.segment(off_dp_, nm_).setZero();
  const Eigen::Matrix<double, kAxes, 1> ys = sensor_shapes_ * x_.segment(off_p_, nm_);
  for (int s = 0; s < kAxes; ++s) x_.segment(off_f_ + s * nf_, nf_) = filt_steady_ * ys(s);
  update_outputs();
}

void Plant::external_step() {
  external_->step(external_out_);
  const ExternalReadout& e = external_out_;
  sensor_m_ = e.sensor_m;
  measured_m_ = e.measured_m;
  bearing_m_ = e.bearing_m;
  sensor_station_m_ = e.sensor_m;   // the emulator gives the filtered sensor only
  coil_current_a_ = e.coil_current_a;
  adc_words_ = e.adc_words;
  for (int k = 0; k < nm_ && k < static_cast<int>(e.modal_m.size()); ++k) x_(off_p_ + k) = e.modal_m[static_cast<size_t>(k)];
  readouts_valid_ = false;
  currents_valid_ = true;
  ++steps_;
  Eigen::Matrix<double, kAxes, 1> xb;
  for (int a = 0; a < kAxes; ++a) xb(a) = bearing_m_[static_cast<size_t>(a)];
  touchdown_.observe(xb, [this] { return time_s(); });   // a rotor at the clearance is reported, not stopped
  angle_ = std::fmod(angle_ + omega_ * step_s_, kTwoPi);
}

void Plant::step() {
  if (external_) {
    external_step();
    return;
  }
  // Inputs of this step: the delayed current reference and the held process noise.
  delay_line_[delay_pos_] = reference_a_;
  delay_pos_ = (delay_pos_ + 1) % delay_line_.size();
  effective_reference_a_ = delay_line_[delay_pos_];  // written delay_line_.size() - 1 steps ago
  if (options_.process_force_std_n > 0.0 && steps_ % static_cast<uint64_t>(noise_hold_steps_) == 0) {
    for (double& f : process_force_n_) f = options_.process_force_std_n * process_noise_.next();
  }

  if (options_.step_method != StepMethod::kTransition) {
    rk4_step();
  } else if (!transition_step()) {
    ++rk4_fallback_steps_;
    rk4_step();
  }

  ++steps_;
  angle_ = std::fmod(angle_ + omega_ * step_s_, kTwoPi);
  update_outputs();
}

void Plant::update_outputs() {
  readouts_valid_ = currents_valid_ = false;  // coil currents and forces: computed when asked (ensure_readouts)
  Eigen::Matrix<double, kAxes, 1> xb, xs;
  xb.noalias() = bearing_shapes_ * x_.segment(off_p_, nm_);
  xs.noalias() = sensor_shapes_ * x_.segment(off_p_, nm_);
  for (int a = 0; a < kAxes; ++a) {
    bearing_m_[static_cast<size_t>(a)] = xb(a);
    sensor_station_m_[static_cast<size_t>(a)] = xs(a);
    sensor_m_[static_cast<size_t>(a)] = filt_c_.dot(x_.segment(off_f_ + a * nf_, nf_));
  }
  touchdown_.observe(xb, [this] { return time_s(); });
  sample_adc();
}

void Plant::ensure_readouts() const {
  if (readouts_valid_) return;
  if (external_) {
    for (size_t a = 0; a < kAxes; ++a) {
      magnetic_force_n_[a] = field_.force(coil_current_a_[a], bearing_m_[a], &field_clamped_);
      contact_force_n_[a] = 0.0;
    }
    readouts_valid_ = true;
    return;
  }
  Outputs out;
  Eigen::Matrix<double, kAxes, 1> total;
  bearing_forces(x_, out, total);
  coil_current_a_ = out.coil_current_a;
  magnetic_force_n_ = out.magnetic_force_n;
  contact_force_n_ = out.contact_force_n;
  readouts_valid_ = true;
}

void Plant::ensure_currents() const {
  if (readouts_valid_ || currents_valid_) return;
  for (int a = 0; a < kAxes; ++a) {  // as in bearing_forces
    const int o = a * nl_;
    const double ref = effective_reference_a_[static_cast<size_t>(a)];
    coil_current_a_[static_cast<size_t>(a)] =
        (nl_ == 1 ? loop_c_(0) * x_(o) : loop_c_.dot(x_.segment(o, nl_))) + loop_d_ * ref;
  }
  currents_valid_ = true;
}

void Plant::sample_adc() {
  for (int s = 0; s < kAxes; ++s) {
    double measured = sensor_m_[static_cast<size_t>(s)];
    if (options_.measurement_std_m > 0.0) measured += options_.measurement_std_m * measurement_noise_.next();
    measured_m_[static_cast<size_t>(s)] = measured;
    const double word = std::round(std::ldexp(adc_.value_pu(adc_.code(measured / position_base_m_)), fx::kFractionBits));
    adc_words_[static_cast<size_t>(s)] = static_cast<int32_t>(fx::saturate(static_cast<int64_t>(word), fx::kVariableBits));
  }
}

int Plant::flexible_mode_index(char plane, int n) const {
  const std::vector<int>& modes = plane == 'y' ? flexible_y_ : flexible_x_;
  if (plane != 'x' && plane != 'y') return -1;
  if (n < 1 || n > static_cast<int>(modes.size())) return -1;
  return modes[static_cast<size_t>(n - 1)];
}

Eigen::VectorXd Plant::bending_mode_weighting_m(char plane) const {
  if (plane != 'x' && plane != 'y') return Eigen::VectorXd();
  const std::vector<int>& modes = plane == 'y' ? flexible_y_ : flexible_x_;
  Eigen::VectorXd out(static_cast<Eigen::Index>(modes.size()));
  for (size_t i = 0; i < modes.size(); ++i) out(static_cast<Eigen::Index>(i)) = x_(off_p_ + modes[i]);
  return out;
}

Eigen::VectorXd Plant::bending_mode_weighting_pu(char plane) const {
  return bending_mode_weighting_m(plane) / position_base_m_;
}

namespace {
std::array<double, 4> first_four(const Eigen::VectorXd& all) {
  std::array<double, 4> out;
  for (Eigen::Index n = 0; n < 4; ++n)
    out[static_cast<size_t>(n)] = n < all.size() ? all(n) : std::numeric_limits<double>::quiet_NaN();
  return out;
}
}  // namespace

std::array<double, 4> Plant::modal_weighting_factors_m(char plane) const {
  return first_four(bending_mode_weighting_m(plane));
}

std::array<double, 4> Plant::modal_weighting_factors_pu(char plane) const {
  return first_four(bending_mode_weighting_pu(plane));
}

}  // namespace amb::plant
