// Test bench of the controller tests (tests/hdl_controller): the Verilated amb_controller in a
// closed loop with the linear per-unit plant of build/model/plant.json (the 12-flexible-mode
// emulator system, ZOH at Ts, double), excited by a seeded scenario (reference steps,
// disturbance steps, measurement noise), next to the golden model and the float reference.
//
// Sample k of a loop: x_m[k] = C_p x_p[k] (+ noise), rounded to ADC words; the controller runs
// the sample (5000 clocks); its DAC words i_c[k] drive the plant for [k, k+1):
// x_p[k+1] = A_p x_p[k] + B_p [i_c[k]; w[k]] -- the timing the controller was designed for
// (gen/closed_loop.py closed_loop: u[k] from x_m[k], held by the ZOH).
#pragma once
#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "amb_controller_model.h"
#include "controller/float_controller.h"
#include "golden/controller_model.h"
#include "model/program_image.h"

namespace amb::test {

constexpr double kLsb = 1.0 / (1 << contract::kFractionBits);
constexpr int kAxes = contract::kAxes;
constexpr int kSampleClocks = static_cast<int>(contract::kSampleClocks);

std::string model_dir();   // build/model
std::string image_dir(const std::string& variant);  // build/model/controller/<variant>/lanes1
// The program image of image_dir(variant), read (host/model), as the wrapper takes it.
model::ControllerProgram controller_program(const std::string& variant);

// The ADC: nearest 24-bit word, clipped at the converter's range.
int64_t adc_word(double pu);
inline double pu(int64_t word) { return static_cast<double>(word) * kLsb; }

// The emulator system of plant.json: inputs [i_c (4), disturbance force (2)], outputs x_m (4).
class LinearPlant {
 public:
  explicit LinearPlant(const std::string& plant_json);
  Eigen::Vector4d output() const { return C_ * x_; }
  void step(const Eigen::Vector4d& i_c, const Eigen::Vector2d& disturbance);
  void reset() { x_.setZero(); }
  const Eigen::MatrixXd& A() const { return A_; }
  const Eigen::MatrixXd& B() const { return B_; }
  const Eigen::MatrixXd& C() const { return C_; }
  int disturbances() const { return static_cast<int>(B_.cols()) - kAxes; }

 private:
  Eigen::MatrixXd A_, B_, C_;
  Eigen::VectorXd x_, u_;
};

// Seeded excitation: references and disturbances as random steps held `hold` samples, Gaussian
// measurement noise. Reference values are exact ADC-word multiples (both loops see the same).
class Scenario {
 public:
  Scenario(uint64_t seed, double reference_pu, double disturbance_pu, double noise_rms_pu, int hold);
  void next();
  const Eigen::Vector4d& reference() const { return reference_; }
  const Eigen::Vector2d& disturbance() const { return disturbance_; }
  const Eigen::Vector4d& noise() const { return noise_; }

 private:
  std::mt19937_64 rng_;
  double reference_pu_, disturbance_pu_, noise_rms_pu_;
  int hold_, k_ = 0;
  Eigen::Vector4d reference_ = Eigen::Vector4d::Zero(), noise_ = Eigen::Vector4d::Zero();
  Eigen::Vector2d disturbance_ = Eigen::Vector2d::Zero();
};

// The default excitation of the closed-loop tests (moderate: the loops stay linear).
Scenario default_scenario(uint64_t seed);

// What program.json says about a compiled variant.
struct VariantProgram {
  std::string variant;
  bool compensated = false;
  int nonzero_coefficients = 0;
  int clocks_predicted = 0;
  int predicted_compute_clocks = 0;
};
VariantProgram read_program(const std::string& variant);
std::vector<std::string> variants();   // controller.json's variant list ({} if it cannot be read)
std::string variants_problem();        // why variants() is empty ("" if it is not)

// Per-sample record of the HDL (from the wrapper's listeners).
struct HdlSample {
  std::vector<golden::ControllerDacEvent> dac_writes;
  int compute_clocks = -1, adc_to_dac_clocks = -1, mac_clocks = -1;
};

// Wires the wrapper's listeners into `record` (cleared by the caller before each sample).
void attach(verilated::AmbControllerModel& hdl, HdlSample& record);

golden::ControllerInterpolator golden_method(verilated::Interpolator method);
controller::InverseMethod float_method(verilated::Interpolator method);
golden::MacLayout controller_layout();
// The golden controller of a variant (sum of areas), its program loaded, states cleared, the
// compensation switch as its program needs (program.json "compensated").
golden::ControllerModel golden_controller(const std::string& variant);

// ---- accuracy: HDL against the float reference -------------------------------------------------
struct AccuracyResult {
  std::string variant;
  int samples = 0;
  bool compensated = false;
  // one step: the float reference stepped from the HDL's state x[k] with the HDL's input words
  double one_step_max_pu = 0;          // max |DAC_hdl - i_c,float| over samples and channels
  double one_step_min_margin_pu = 1e9; // min (bound - error) over samples and channels
  double one_step_max_bound_pu = 0;    // the largest per-sample bound
  int one_step_violations = 0;         // samples x channels where the error exceeded its bound
  // free running: HDL loop against a float loop (float controller, own plant, same scenario)
  double closed_loop_max_pu = 0;       // max |DAC_hdl - i_c,float| over samples and channels
  double closed_loop_bound_pu = -1;    // propagated bound (linear variants), -1 if none
  double closed_loop_spectral_radius = 0;
  // run figures
  int max_compute_clocks = 0, max_adc_to_dac_clocks = 0, min_adc_to_dac_clocks = 1 << 30;
  uint32_t mac_saturations = 0, interp_saturations = 0, interp_clamps = 0, overruns = 0, dac_missing = 0;
  double max_state_pu = 0, max_output_pu = 0;
};
AccuracyResult measure_accuracy(const std::string& variant, int samples, uint64_t seed,
                                verilated::Interpolator method = verilated::Interpolator::kSumOfAreas);

}  // namespace amb::test
