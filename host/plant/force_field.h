// Bicubic interpolation of the bearing force law F(i_c, x) on its uniform grid (force_field.json).
//
// Cubic convolution (Catmull-Rom, Keys' a = -1/2) in both directions: it passes through every
// grid value, is continuous with a continuous gradient (the RK4 integrator keeps its order
// across cells) and its error falls with the third power of the grid step. At the grid's border
// a ghost row/column is extrapolated linearly; a point outside the grid is clamped onto it and
// reported (the touchdown bearings keep the rotor well inside, see config/bench_plant.toml).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "plant/model.h"

namespace amb::plant {

class ForceField {
 public:
  explicit ForceField(const ForceFieldTable& table)
      : current_start_(table.current_start_a),
        current_scale_(1.0 / table.current_step_a),
        position_start_(table.position_start_m),
        position_scale_(1.0 / table.position_step_m),
        n_current_(table.current_count),
        n_position_(table.position_count),
        stride_(table.position_count + 2),
        padded_(static_cast<size_t>(table.current_count + 2) * static_cast<size_t>(table.position_count + 2)) {
    // padded_(i + 1, k + 1) = table(i, k); ghosts by linear extrapolation (rows, then columns).
    auto at = [this](int i, int k) -> double& { return padded_[static_cast<size_t>(i) * stride_ + static_cast<size_t>(k)]; };
    for (int i = 0; i < n_current_; ++i)
      for (int k = 0; k < n_position_; ++k)
        at(i + 1, k + 1) = table.force_n[static_cast<size_t>(i) * static_cast<size_t>(n_position_) + static_cast<size_t>(k)];
    for (int k = 1; k <= n_position_; ++k) {
      at(0, k) = 2.0 * at(1, k) - at(2, k);
      at(n_current_ + 1, k) = 2.0 * at(n_current_, k) - at(n_current_ - 1, k);
    }
    for (int i = 0; i <= n_current_ + 1; ++i) {
      at(i, 0) = 2.0 * at(i, 1) - at(i, 2);
      at(i, n_position_ + 1) = 2.0 * at(i, n_position_) - at(i, n_position_ - 1);
    }
  }

  // Force (N) toward the + magnet at control current `current_a` (A) and rotor position
  // `position_m` (m, toward the + magnet). *clamped is set (never cleared) when the point lay
  // outside the grid and was clamped onto it.
  double force(double current_a, double position_m, bool* clamped = nullptr) const {
    double u = (current_a - current_start_) * current_scale_;
    double v = (position_m - position_start_) * position_scale_;
    const double u_max = n_current_ - 1, v_max = n_position_ - 1;
    if (!(u >= 0.0 && u <= u_max && v >= 0.0 && v <= v_max)) {
      if (clamped) *clamped = true;
      u = std::isnan(u) ? 0.0 : std::clamp(u, 0.0, u_max);
      v = std::isnan(v) ? 0.0 : std::clamp(v, 0.0, v_max);
    }
    const int i = std::min(static_cast<int>(u), n_current_ - 2);  // cell [i, i+1] of the table
    const int k = std::min(static_cast<int>(v), n_position_ - 2);
    double wu[4], wv[4];
    weights(u - i, wu);
    weights(v - k, wv);
    // table index i-1 .. i+2 is padded index i .. i+3
    const double* row = &padded_[static_cast<size_t>(i) * stride_ + static_cast<size_t>(k)];
    double sum = 0.0;
    for (int a = 0; a < 4; ++a, row += stride_) {
      sum += wu[a] * (wv[0] * row[0] + wv[1] * row[1] + wv[2] * row[2] + wv[3] * row[3]);
    }
    return sum;
  }

  double current_min_a() const { return current_start_; }
  double current_max_a() const { return current_start_ + (n_current_ - 1) / current_scale_; }
  double position_min_m() const { return position_start_; }
  double position_max_m() const { return position_start_ + (n_position_ - 1) / position_scale_; }

 private:
  // Catmull-Rom weights of the nodes -1, 0, 1, 2 around a point at t in [0, 1] of its cell.
  static void weights(double t, double w[4]) {
    const double t2 = t * t, t3 = t2 * t;
    w[0] = 0.5 * (-t3 + 2.0 * t2 - t);
    w[1] = 0.5 * (3.0 * t3 - 5.0 * t2 + 2.0);
    w[2] = 0.5 * (-3.0 * t3 + 4.0 * t2 + t);
    w[3] = 0.5 * (t3 - t2);
  }

  double current_start_, current_scale_, position_start_, position_scale_;
  int n_current_, n_position_;
  size_t stride_;
  std::vector<double> padded_;
};

}  // namespace amb::plant
