#include "plant/touchdown.h"

#include "plant/option_error.h"

namespace amb::plant {

Touchdown::Touchdown(const PlantOptions& o, double air_gap_m)
    : enabled_(o.touchdown),
      clearance_m_(o.touchdown_clearance_m),
      clearance_squared_(o.touchdown_clearance_m * o.touchdown_clearance_m),
      stiffness_n_per_m_(o.touchdown_stiffness_n_per_m),
      damping_n_s_per_m_(o.touchdown_damping_n_s_per_m) {
  if (!enabled_) return;
  if (!(clearance_m_ > 0.0 && clearance_m_ < air_gap_m))
    bad_option("touchdown_clearance_m", option_value(clearance_m_) + " m must lie in (0, air gap " +
                                            option_value(air_gap_m) + " m)");
  if (!(stiffness_n_per_m_ > 0.0)) bad_option("touchdown_stiffness_n_per_m", "must be positive");
  if (!(damping_n_s_per_m_ >= 0.0)) bad_option("touchdown_damping_n_s_per_m", "must be >= 0");
}

}  // namespace amb::plant
