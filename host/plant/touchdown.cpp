#include "plant/touchdown.h"

#include <algorithm>
#include <sstream>
#include <stdexcept>
#include <string>

namespace amb::plant {

Touchdown::Touchdown(const PlantOptions& o, double air_gap_m)
    : enabled_(o.touchdown),
      clearance_m_(o.touchdown_clearance_m),
      clearance_squared_(o.touchdown_clearance_m * o.touchdown_clearance_m),
      stiffness_n_per_m_(o.touchdown_stiffness_n_per_m),
      damping_n_s_per_m_(o.touchdown_damping_n_s_per_m) {
  if (!enabled_) return;
  auto bad = [](const std::string& field, const std::string& problem) {
    throw std::invalid_argument("PlantOptions." + field + ": " + problem);
  };
  if (!(clearance_m_ > 0.0 && clearance_m_ < air_gap_m)) {
    std::ostringstream s;
    s << clearance_m_ << " m must lie in (0, air gap " << air_gap_m << " m)";
    bad("touchdown_clearance_m", s.str());
  }
  if (!(stiffness_n_per_m_ > 0.0)) bad("touchdown_stiffness_n_per_m", "must be positive");
  if (!(damping_n_s_per_m_ >= 0.0)) bad("touchdown_damping_n_s_per_m", "must be >= 0");
}

void Touchdown::observe(const Eigen::Matrix<double, kAxes, 1>& xb, double time_s) {
  for (size_t b = 0; b < 2; ++b) {
    const double x = xb(static_cast<Eigen::Index>(2 * b)), y = xb(static_cast<Eigen::Index>(2 * b + 1));
    const double r = std::sqrt(x * x + y * y);
    state_.max_radial_displacement_m[b] = std::max(state_.max_radial_displacement_m[b], r);
    const double penetration = enabled_ ? r - clearance_m_ : 0.0;
    const bool contact = penetration > 0.0;
    state_.in_contact[b] = contact;
    state_.penetration_m[b] = contact ? penetration : 0.0;
    if (contact) {
      if (!state_.touched[b]) state_.first_contact_s[b] = time_s;
      state_.touched[b] = true;
      state_.max_penetration_m[b] = std::max(state_.max_penetration_m[b], penetration);
    }
  }
}

}  // namespace amb::plant
