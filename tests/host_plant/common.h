// Shared helpers of the host plant tests.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

#include "model/plant_model.h"
#include "plant/model.h"
#include "plant/plant.h"

namespace amb_test {

inline std::filesystem::path model_dir() {
  if (const char* env = std::getenv("AMB_MODEL_DIR")) return env;
  return AMB_MODEL_DIR;
}

// The generated model, loaded once.
inline const amb::plant::PlantModel& model() {
  static const amb::plant::PlantModel m = amb::model::load_plant_model(model_dir());
  return m;
}

// Options with every random, nonlinear-contact and delay effect switched off.
inline amb::plant::PlantOptions quiet_options() {
  amb::plant::PlantOptions o = model().defaults;
  o.process_force_std_n = 0.0;
  o.measurement_std_m = 0.0;
  o.unbalance.clear();
  o.gravity = false;
  return o;
}

// A decentralised PD position controller per bearing axis from the sensor on the same side, at the
// sample period Ts (backward-difference velocity), as a stand-in for the HDL controller: net
// stiffness k_x and damping ratio ~0.3 of the rigid modes (about 27 kg per bearing). More
// derivative gain (0.7) destabilises the 5th bending mode (1.7 kHz, 0.05 % damping) by spillover
// through the non-collocated sensors: a real effect of this plant, not wanted in these tests.
class PdController {
 public:
  explicit PdController(const amb::plant::PlantModel& m)
      : proportional_(2.0 * m.position_stiffness / m.current_stiffness),
        derivative_(2.0 * 0.3 * std::sqrt(m.position_stiffness * 27.0) / m.current_stiffness),
        ts_(m.ts_s) {}

  amb::plant::Axes update(const amb::plant::Axes& sensor_m) {
    amb::plant::Axes current{};
    for (size_t a = 0; a < current.size(); ++a) {
      const double velocity = started_ ? (sensor_m[a] - previous_[a]) / ts_ : 0.0;
      current[a] = -(proportional_ * sensor_m[a] + derivative_ * velocity);
    }
    previous_ = sensor_m;
    started_ = true;
    return current;
  }

 private:
  double proportional_, derivative_, ts_;
  amb::plant::Axes previous_{};
  bool started_ = false;
};

}  // namespace amb_test
