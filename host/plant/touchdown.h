#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "plant/model.h"

namespace amb::plant {

// Touchdown (retainer) bearings: index 0 = bearing A, 1 = bearing B.
struct TouchdownState {
  std::array<bool, 2> in_contact{};                // radial displacement beyond the clearance now
  std::array<bool, 2> touched{};                   // ever since the start (the touchdown flag)
  std::array<double, 2> first_contact_s{std::numeric_limits<double>::quiet_NaN(),
                                        std::numeric_limits<double>::quiet_NaN()};  // end of the first step in contact
  std::array<double, 2> penetration_m{};           // radial displacement beyond the clearance now
  std::array<double, 2> max_penetration_m{};       // largest so far
  std::array<double, 2> max_radial_displacement_m{};  // largest radial bearing displacement so far
  bool any() const { return touched[0] || touched[1]; }
};

// The retainer bearing at each magnetic bearing: a radial clearance, and beyond it a spring-damper
// along the radial normal that only pushes (no adhesion) and has no friction (no backward whirl).
// Disabled (PlantOptions::touchdown false) it never touches, but still records the largest radial
// displacement.
class Touchdown {
 public:
  Touchdown() = default;
  // Throws std::invalid_argument naming the PlantOptions field when the retainer does not fit the
  // air gap or its stiffness or damping is out of range.
  Touchdown(const PlantOptions& options, double air_gap_m);

  bool enabled() const { return enabled_; }

  // The contact force on bearing b's (x, y) axes for its displacement (bx, by) and velocity (vx,
  // vy); false and no force while inside the clearance. Inline: the RK4 derivative calls it.
  bool contact_force(double bx, double by, double vx, double vy, double force_n[2]) const {
    const double r2 = bx * bx + by * by;
    if (!(r2 > clearance_squared_)) return false;
    const double r = std::sqrt(r2);
    const double penetration = r - clearance_m_;
    const double nx = bx / r, ny = by / r;
    const double rate = nx * vx + ny * vy;
    const double normal = std::max(0.0, stiffness_n_per_m_ * penetration + damping_n_s_per_m_ * rate);
    force_n[0] = -(normal * nx);
    force_n[1] = -(normal * ny);
    return true;
  }

  // Whether bearing b at (bx, by) moving at (vx, vy) can reach the retainer within h seconds:
  // radial displacement plus twice the distance the velocity covers, beyond the clearance less 0.1 %.
  bool may_reach(double bx, double by, double vx, double vy, double h_s) const {
    const double reach = (1.0 - 1e-3) * clearance_m_;
    const double r = std::sqrt(bx * bx + by * by);
    const double speed = std::sqrt(vx * vx + vy * vy);
    return r + 2.0 * speed * h_s > reach;
  }

  // Records the state at the bearing displacements xb (axis order A x, A y, B x, B y); now_s()
  // gives the time, asked only at a bearing's first contact (this runs every plant step).
  template <class Now>
  void observe(const Eigen::Matrix<double, kAxes, 1>& xb, Now now_s) {
    for (size_t b = 0; b < 2; ++b) {
      const double x = xb(static_cast<Eigen::Index>(2 * b)), y = xb(static_cast<Eigen::Index>(2 * b + 1));
      const double r = std::sqrt(x * x + y * y);
      state_.max_radial_displacement_m[b] = std::max(state_.max_radial_displacement_m[b], r);
      const double penetration = enabled_ ? r - clearance_m_ : 0.0;
      const bool contact = penetration > 0.0;
      state_.in_contact[b] = contact;
      state_.penetration_m[b] = contact ? penetration : 0.0;
      if (contact) {
        if (!state_.touched[b]) state_.first_contact_s[b] = now_s();
        state_.touched[b] = true;
        state_.max_penetration_m[b] = std::max(state_.max_penetration_m[b], penetration);
      }
    }
  }
  const TouchdownState& state() const { return state_; }
  void reset() { state_ = TouchdownState{}; }

 private:
  bool enabled_ = false;
  double clearance_m_ = 0.0, clearance_squared_ = 0.0;
  double stiffness_n_per_m_ = 0.0, damping_n_s_per_m_ = 0.0;
  TouchdownState state_;
};

}  // namespace amb::plant
