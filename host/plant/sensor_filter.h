// The sensor filter of one sensor axis: a Butterworth low-pass of plant.json's sensor_filter
// {order, cutoff_hz} with unit DC gain (the generator's gen.statespace.sensor_filter: scipy's
// butter + tf2ss; the same transfer function, here in controllable canonical form of the
// normalised filter with time scaled by the cutoff, H(s) = H_n(s / wc), so no coefficient grows
// like wc^n).
#pragma once

#include <Eigen/Dense>
#include <complex>
#include <stdexcept>
#include <vector>

namespace amb::plant {

struct LowPass {
  Eigen::MatrixXd a;     // x' = a x + b u, y = c x
  Eigen::VectorXd b;
  Eigen::RowVectorXd c;
};

inline LowPass butterworth_lowpass(int order, double cutoff_rad_s) {
  if (order < 1 || order > 8) throw std::invalid_argument("butterworth_lowpass: order must be in [1, 8]");
  if (!(cutoff_rad_s > 0.0)) throw std::invalid_argument("butterworth_lowpass: the cutoff must be positive");
  constexpr double kPi = 3.14159265358979323846;
  // Denominator of the normalised filter: the product over its poles on the unit circle's left half.
  std::vector<std::complex<double>> poly{1.0};  // monic, highest power first
  for (int k = 0; k < order; ++k) {
    const std::complex<double> pole = std::polar(1.0, kPi * (2.0 * k + order + 1.0) / (2.0 * order));
    std::vector<std::complex<double>> next(poly.size() + 1, 0.0);
    for (size_t n = 0; n < poly.size(); ++n) {
      next[n] += poly[n];
      next[n + 1] -= pole * poly[n];
    }
    poly = next;
  }
  LowPass f;
  f.a = Eigen::MatrixXd::Zero(order, order);
  f.b = Eigen::VectorXd::Zero(order);
  f.c = Eigen::RowVectorXd::Zero(order);
  for (int n = 0; n + 1 < order; ++n) f.a(n, n + 1) = 1.0;
  for (int n = 0; n < order; ++n) f.a(order - 1, n) = -poly[static_cast<size_t>(order - n)].real();
  f.b(order - 1) = 1.0;
  f.c(0) = poly[static_cast<size_t>(order)].real();  // the constant term (= 1): unit DC gain
  f.a *= cutoff_rad_s;
  f.b *= cutoff_rad_s;
  return f;
}

}  // namespace amb::plant
