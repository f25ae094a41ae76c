#include "bench/iso14839.h"

#include <cmath>

namespace amb::bench {

namespace {

std::string zone_of(double value, const std::array<double, 3>& limits) {
  if (!std::isfinite(value)) return "D";
  if (value < limits[0]) return "A";
  if (value < limits[1]) return "B";
  if (value < limits[2]) return "C";
  return "D";
}

}  // namespace

std::string sensitivity_zone(double peak_magnitude) { return zone_of(peak_magnitude, kSensitivityZoneLimits); }

std::string vibration_zone(double displacement_over_clearance) {
  return zone_of(displacement_over_clearance, kVibrationZoneLimits);
}

void BearingVibration::on_plant_step(const Scheduler& s) {
  if (s.clock() < from_clock_) return;
  measured_ = true;
  const plant::Axes& b = s.plant().bearing_displacement_m();  // A x, A y, B x, B y
  for (size_t k = 0; k < 2; ++k) {
    const double r = std::hypot(b[2 * k], b[2 * k + 1]);
    if (!(r <= peak_m_[k])) {  // a NaN displacement is kept: it classifies as D
      peak_m_[k] = r;
      peak_time_s_[k] = s.time_s();
    }
  }
}

}  // namespace amb::bench
