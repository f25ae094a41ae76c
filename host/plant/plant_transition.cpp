// The transition step of the plant (plant.h, "Integration"): the linear part exactly, the force
// field's residual held over the step at its mid-step value; RK4 takes a step whose retainer
// contact could switch on within it.
#include <cmath>
#include <unsupported/Eigen/MatrixFunctions>

#include "plant/plant.h"

namespace amb::plant {

// The continuous matrix of z = [x; cos, sin; reference; held force; 1] at omega = 0 without
// unbalance (select_transition adds the speed's terms and takes exp(A h)).
void Plant::init_transition() {
  off_osc_ = n_;
  off_u_ = n_ + 2;
  nz_ = off_u_ + 2 * kAxes + 1;
  Eigen::MatrixXd& a = linear_a_;
  a = Eigen::MatrixXd::Zero(nz_, nz_);
  a.block(off_p_, off_dp_, nm_, nm_).setIdentity();
  a.block(off_dp_, off_p_, nm_, nm_) = -minv_kc_.leftCols(nm_);  // -M^-1 K
  a.block(off_dp_, off_dp_, nm_, nm_) = -minv_c_;                  // -M^-1 C (the gyroscopic term per speed)
  // magnets linearised (2): M^-1 Phi_b^T (k_i i + k_x Phi_b p), i = C x_loop + D ref
  a.block(off_dp_, off_p_, nm_, nm_) += position_stiffness_ * minv_bearing_ * bearing_shapes_;
  for (int ax = 0; ax < kAxes; ++ax) {
    const Eigen::VectorXd col = minv_bearing_.col(ax);
    a.block(ax * nl_, ax * nl_, nl_, nl_) = loop_a_;
    a.block(ax * nl_, off_u_ + ax, nl_, 1) = loop_b_;
    a.block(off_dp_, ax * nl_, nm_, nl_) = current_stiffness_ * col * loop_c_;
    a.block(off_dp_, off_u_ + ax, nm_, 1) = (current_stiffness_ * loop_d_) * col;
    a.block(off_dp_, off_u_ + kAxes + ax, nm_, 1) = col;  // held force on the bearing axis
  }
  if (options_.gravity) a.block(off_dp_, off_u_ + 2 * kAxes, nm_, 1) = gravity_accel_;
  for (int sa = 0; sa < kAxes; ++sa) {
    const int r = off_f_ + sa * nf_;
    a.block(r, r, nf_, nf_) = filt_a_;
    a.block(r, off_p_, nf_, nm_) = filt_b_ * sensor_shapes_.row(sa);
  }
  z_ = Eigen::VectorXd::Zero(nz_);
  mid_ = Eigen::VectorXd::Zero(2 * kAxes);
}

void Plant::select_transition() {
  for (size_t k = 0; k < transitions_.size(); ++k) {
    if (transitions_[k].omega == omega_) {
      transition_ = static_cast<int>(k);
      return;
    }
  }
  Eigen::MatrixXd a = linear_a_;
  a.block(off_dp_, off_dp_, nm_, nm_) -= omega_ * minv_g_;
  // the rotor angle's oscillator: d/dt [cos; sin] = omega [-sin; cos]
  a(off_osc_, off_osc_ + 1) = -omega_;
  a(off_osc_ + 1, off_osc_) = omega_;
  // unbalance U Omega^2 [cos(angle + phase), sin(angle + phase)] = U Omega^2 R(phase) [cos; sin]
  const double w2 = omega_ * omega_;
  for (size_t e = 0; e < unbalance_u_.size(); ++e) {
    const double f = unbalance_u_[e] * w2, cp = unbalance_cos_[e], sp = unbalance_sin_[e];
    const auto mx = minv_unbalance_.col(2 * static_cast<Eigen::Index>(e));
    const auto my = minv_unbalance_.col(2 * static_cast<Eigen::Index>(e) + 1);
    a.block(off_dp_, off_osc_, nm_, 1) += f * (cp * mx + sp * my);
    a.block(off_dp_, off_osc_ + 1, nm_, 1) += f * (cp * my - sp * mx);
  }
  const Eigen::MatrixXd scaled = a * (0.5 * step_s_);
  const Eigen::MatrixXd half = scaled.exp();
  const Eigen::MatrixXd full = half * half;
  Transition t;
  t.omega = omega_;
  t.step.assign(full.topRows(n_));
  Eigen::MatrixXd mid = Eigen::MatrixXd::Zero(2 * kAxes, nz_);
  for (int ax = 0; ax < kAxes; ++ax) {
    mid.row(ax) = loop_c_ * half.middleRows(ax * nl_, nl_);
    mid(ax, off_u_ + ax) += loop_d_;
  }
  mid.bottomRows(kAxes) = bearing_shapes_ * half.middleRows(off_p_, nm_);
  t.mid.assign(mid);
  constexpr size_t kCacheSize = 16;
  if (transitions_.size() >= kCacheSize) transitions_.erase(transitions_.begin());
  transitions_.push_back(std::move(t));
  transition_ = static_cast<int>(transitions_.size()) - 1;
}

bool Plant::transition_step() {
  const double h = step_s_;
  if (touchdown_.enabled()) {
    // Contact possible within the step: radial displacement now (bearing_m_ is of x_) plus twice
    // the distance the present velocity covers in a step, beyond the clearance less 0.1 %.
    double vb[kAxes] = {0.0, 0.0, 0.0, 0.0};
    const double* v = x_.data() + off_dp_;
    const double* phi = bearing_shapes_t_.data();
    for (int k = 0; k < nm_; ++k, phi += kAxes)
      for (int ax = 0; ax < kAxes; ++ax) vb[ax] += phi[ax] * v[k];
    for (int b = 0; b < 2; ++b) {
      const double bx = bearing_m_[static_cast<size_t>(2 * b)], by = bearing_m_[static_cast<size_t>(2 * b + 1)];
      if (touchdown_.may_reach(bx, by, vb[2 * b], vb[2 * b + 1], h)) return false;
    }
  }
  const Transition& t = transitions_[static_cast<size_t>(transition_)];
  z_.head(n_) = x_;
  if (!unbalance_u_.empty() && omega_ != 0.0) {
    z_(off_osc_) = std::cos(angle_);
    z_(off_osc_ + 1) = std::sin(angle_);
  }  // else the oscillator's columns are zero (no unbalance force) and z_ keeps 0
  double held[kAxes];
  for (int ax = 0; ax < kAxes; ++ax) {
    z_(off_u_ + ax) = effective_reference_a_[static_cast<size_t>(ax)];
    held[ax] = process_force_n_[static_cast<size_t>(ax)];
  }
  held[0] += disturbance_x_n_;
  held[1] += disturbance_y_n_;
  z_(off_u_ + 2 * kAxes) = 1.0;
  if (!options_.linear_forces) {
    // The residual at the mid-step state the linear part predicts with the last step's residual.
    for (int ax = 0; ax < kAxes; ++ax) z_(off_u_ + kAxes + ax) = held[ax] + residual_n_[static_cast<size_t>(ax)];
    t.mid.apply(z_, mid_);
    for (int ax = 0; ax < kAxes; ++ax) {
      const double i = mid_(ax), xb = mid_(kAxes + ax);
      residual_n_[static_cast<size_t>(ax)] =
          field_.force(i, xb, &field_clamped_) - (current_stiffness_ * i + position_stiffness_ * xb);
    }
  }
  for (int ax = 0; ax < kAxes; ++ax) z_(off_u_ + kAxes + ax) = held[ax] + residual_n_[static_cast<size_t>(ax)];
  t.step.apply(z_, x_);
  return true;
}

}  // namespace amb::plant
