// The RK4 step of the plant (plant.h, "Integration") and the nonlinear right-hand side it
// integrates: the current loops, the bearing forces (force field, retainer contact, noise,
// disturbance), the modal rotor and the sensor filters.
#include <algorithm>
#include <cmath>

#include "plant/plant.h"

namespace amb::plant {

void Plant::bearing_forces(const Eigen::VectorXd& x, Outputs& out, Eigen::Matrix<double, kAxes, 1>& total) const {
  // Closed current loops (3): coil current i_m = C x_a + D i_ref (delayed reference).
  for (int a = 0; a < kAxes; ++a) {
    const int o = a * nl_;
    const double ref = effective_reference_a_[static_cast<size_t>(a)];
    out.coil_current_a[static_cast<size_t>(a)] =
        (nl_ == 1 ? loop_c_(0) * x(o) : loop_c_.dot(x.segment(o, nl_))) + loop_d_ * ref;
  }
  // Bearing displacements and velocities: Phi_b p and Phi_b dp in one pass over the modes (a
  // hand loop over the transposed shapes: Eigen's products are slow at this size).
  double xb[kAxes] = {0.0, 0.0, 0.0, 0.0}, vb[kAxes] = {0.0, 0.0, 0.0, 0.0};
  {
    const double* p = x.data() + off_p_;
    const double* v = p + nm_;
    const double* phi = bearing_shapes_t_.data();
    for (int k = 0; k < nm_; ++k, phi += kAxes) {
      for (int a = 0; a < kAxes; ++a) {
        xb[a] += phi[a] * p[k];
        vb[a] += phi[a] * v[k];
      }
    }
  }

  // Magnets (force field or eq. (2)), process noise, touchdown contact, disturbance at bearing A.
  for (int a = 0; a < kAxes; ++a) {
    const double i = out.coil_current_a[static_cast<size_t>(a)];
    const double magnet = options_.linear_forces ? current_stiffness_ * i + position_stiffness_ * xb[a]
                                                 : field_.force(i, xb[a], &field_clamped_);
    out.magnetic_force_n[static_cast<size_t>(a)] = magnet;
    out.contact_force_n[static_cast<size_t>(a)] = 0.0;
    total(a) = magnet + process_force_n_[static_cast<size_t>(a)];
  }
  if (touchdown_.enabled()) {
    for (int b = 0; b < 2; ++b) {
      double contact[2];
      if (touchdown_.contact_force(xb[2 * b], xb[2 * b + 1], vb[2 * b], vb[2 * b + 1], contact)) {
        out.contact_force_n[static_cast<size_t>(2 * b)] = contact[0];
        out.contact_force_n[static_cast<size_t>(2 * b + 1)] = contact[1];
        total(2 * b) += contact[0];
        total(2 * b + 1) += contact[1];
      }
    }
  }
  total(0) += disturbance_x_n_;
  total(1) += disturbance_y_n_;
}

void Plant::derivative(const Eigen::VectorXd& x, int stage, Eigen::VectorXd& dx) {
  // Closed current loops (3), driven by the delayed reference.
  for (int a = 0; a < kAxes; ++a) {
    const int o = a * nl_;
    const double ref = effective_reference_a_[static_cast<size_t>(a)];
    if (nl_ == 1) {
      dx(o) = loop_a_(0, 0) * x(o) + loop_b_(0) * ref;
    } else {
      dx.segment(o, nl_).noalias() = loop_a_ * x.segment(o, nl_);
      dx.segment(o, nl_) += loop_b_ * ref;
    }
  }
  Outputs scratch;
  Eigen::Matrix<double, kAxes, 1> fb;
  bearing_forces(x, scratch, fb);
  const auto p = x.segment(off_p_, nm_);
  const auto v = x.segment(off_dp_, nm_);

  // Modal rotor (8).
  dx.segment(off_p_, nm_) = v;
  auto acc = dx.segment(off_dp_, nm_);
  acc.noalias() = minv_bearing_ * fb;
  acc.noalias() -= minv_kc_ * x.segment(off_p_, 2 * nm_);  // M^-1 (K p + (C + Omega G) dp)
  if (!unbalance_u_.empty() && omega_ != 0.0) {
    // U Omega^2 along the unbalance's direction: rotor angle at this stage plus its phase.
    const double c = stage_cos_[static_cast<size_t>(stage)], s = stage_sin_[static_cast<size_t>(stage)];
    const double w2 = omega_ * omega_;
    for (size_t e = 0; e < unbalance_u_.size(); ++e) {
      const double f = unbalance_u_[e] * w2;
      const double cp = unbalance_cos_[e], sp = unbalance_sin_[e];
      unbalance_force_(2 * static_cast<Eigen::Index>(e)) = f * (c * cp - s * sp);      // cos(angle + phase)
      unbalance_force_(2 * static_cast<Eigen::Index>(e) + 1) = f * (s * cp + c * sp);  // sin(angle + phase)
    }
    acc.noalias() += minv_unbalance_ * unbalance_force_;
  }
  if (options_.gravity) acc += gravity_accel_;

  // Sensor filters, driven by the rotor displacement at the sensors.
  Eigen::Matrix<double, kAxes, 1> ys;
  ys = sensor_shapes_.lazyProduct(p);
  for (int s = 0; s < kAxes; ++s) {
    const int o = off_f_ + s * nf_;
    if (nf_ == 1) {
      dx(o) = filt_a_(0, 0) * x(o) + filt_b_(0) * ys(s);
    } else {
      dx.segment(o, nf_).noalias() = filt_a_ * x.segment(o, nf_);
      dx.segment(o, nf_) += filt_b_ * ys(s);
    }
  }
}

void Plant::rk4_step() {
  const double h = step_s_;
  if (!unbalance_u_.empty() && omega_ != 0.0) {
    // rotor angle at the start, middle and end of the step
    for (int n = 0; n < 3; ++n) {
      const double angle = angle_ + omega_ * (0.5 * h * n);
      stage_cos_[static_cast<size_t>(n)] = std::cos(angle);
      stage_sin_[static_cast<size_t>(n)] = std::sin(angle);
    }
  }
  derivative(x_, 0, k1_);
  stage_ = x_;
  stage_ += (0.5 * h) * k1_;
  derivative(stage_, 1, k2_);
  stage_ = x_;
  stage_ += (0.5 * h) * k2_;
  derivative(stage_, 1, k3_);
  stage_ = x_;
  stage_ += h * k3_;
  derivative(stage_, 2, k4_);
  x_ += (h / 6.0) * k1_;
  x_ += (h / 3.0) * k2_;
  x_ += (h / 3.0) * k3_;
  x_ += (h / 6.0) * k4_;
}

}  // namespace amb::plant
