// amb_plant.fmu: the bench's nonlinear C++ plant (host/plant/plant.h), the same library and the
// same model files (resources/model) as hil_bench (docs/fmi.md).
//
// Time: the FMU's time t is plant clock t x 100 MHz. A communication step [t_k, t_k + h) is a
// whole number of the plant's integration steps P (step_clocks, 500 = 5 us by default). Inputs set
// before fmi2DoStep: the disturbance is held from t_k (as the bench holds a scheduled force from
// its sample instant); each current command j takes effect at t_k + current_command_clock_j,
// rounded up to the integration step grid, and is held from there. That is how hil_bench's plant
// takes a DAC write (host/bench/scheduler.h): from its next step boundary at or after the write's
// clock. A command whose clock rounds up to t_k + h or later is kept and applied at the next step's
// start. So with the controller FMU stepped first over [t_k, t_k + h) and its DAC words and write
// clocks fed here before this step (a Gauss-Seidel order), the plant sees every word at the clock
// the bench's plant does, without a delay of a whole sample.
#include <cmath>
#include <vector>
#include <stdexcept>

#include "amb_contract.h"
#include "fmi/unit.h"
#include "golden/fixed_point.h"
#include "model/bundle.h"
#include "plant/plant.h"

namespace amb::fmi {
namespace {

class PlantUnit final : public Unit {
 public:
  explicit PlantUnit(const std::string& resources) : model_dir_(resources + "/model") {
    bundle_ = model::ModelBundle::load(model_dir_);
    const plant::PlantModel& pm = bundle_->plant();
    const plant::PlantOptions& d = pm.defaults;
    const std::string pos = position_base_text(pm.position_base_m), cur = current_base_text(pm.current_base_a);

    plant_model_ = add({"plant_model", Type::kString, Causality::kParameter, Variability::kFixed, "",
                        "reduced: plant.json, 4 rigid + 12 flexible modes (the paper's test plant); full: "
                        "plant_full.json, every FE bending mode below 10 kHz",
                        0.0, "reduced"});
    seed_ = add({"seed", Type::kInteger, Causality::kParameter, Variability::kFixed, "",
                 "noise seed (hil_bench --seed; its default is config/bench_plant.toml noise.seed)",
                 static_cast<double>(d.seed), ""});
    noise_ = add({"noise", Type::kBoolean, Causality::kParameter, Variability::kFixed, "",
                  "process and measurement noise of config/bench_plant.toml on (as in hil_bench) or off", 1.0, ""});
    touchdown_ = add({"touchdown", Type::kBoolean, Causality::kParameter, Variability::kFixed, "",
                      "the retainer (touchdown) bearings at both magnetic bearings", d.touchdown ? 1.0 : 0.0, ""});
    speed_ = add({"speed", Type::kReal, Causality::kParameter, Variability::kFixed, "rpm",
                  "rotor speed, held (gyroscopic coupling, unbalance)", 0.0, ""});
    step_clocks_ = add({"step_clocks", Type::kInteger, Causality::kParameter, Variability::kFixed, "",
                        "integration step in 10 ns clocks, a divisor of 5000 and of the modulation delay "
                        "(hil_bench --plant-step)",
                        static_cast<double>(d.step_clocks), ""});
    step_method_ = add({"step_method", Type::kString, Causality::kParameter, Variability::kFixed, "",
                        "rk4 (classical Runge-Kutta on the nonlinear state) or transition (hil_bench --plant-method)",
                        0.0, plant::step_method_name(d.step_method)});
    for (int j = 0; j < kAxes; ++j)
      command_pu_[j] = add({std::string("current_command_") + kAxisNames[j] + "_pu", Type::kReal, Causality::kInput,
                            Variability::kDiscrete, "pu",
                            std::string("coil current command of bearing axis ") + kAxisNames[j] + ", " + cur +
                                "; rounded to the 24-bit Q1.22 DAC word (2^-22 pu), then the plant's DAC and "
                                "amplifier limit",
                            0.0, ""});
    for (int j = 0; j < kAxes; ++j)
      command_clock_[j] = add({std::string("current_command_clock_") + kAxisNames[j], Type::kInteger,
                               Causality::kInput, Variability::kDiscrete, "",
                               std::string("10 ns clocks from the step's start at which current_command_") +
                                   kAxisNames[j] + "_pu takes effect (rounded up to the integration step; -1 or 0: "
                                   "from the step's start); the controller FMU's dac_write_clock_" + kAxisNames[j],
                               0.0, ""});
    const std::string force = "1 pu = " + fixed(pm.force_base_n, 3) + " N";
    for (int a = 0; a < 2; ++a) {
      const std::string xy = a == 0 ? "x" : "y";
      disturbance_n_[a] = add({"disturbance_" + xy + "_n", Type::kReal, Causality::kInput, Variability::kDiscrete, "N",
                               "disturbance force at bearing A in " + xy + ", held from the step's start; the force "
                               "applied is disturbance_" + xy + "_n + disturbance_" + xy + "_pu x " +
                                   fixed(pm.force_base_n, 3) + " N",
                               0.0, ""});
      disturbance_pu_[a] = add({"disturbance_" + xy + "_pu", Type::kReal, Causality::kInput, Variability::kDiscrete,
                                "pu", "the same force in pu (" + force + "), added to disturbance_" + xy + "_n",
                                0.0, ""});
    }
    for (int j = 0; j < kAxes; ++j)
      sensor_pu_[j] = add({std::string("sensor_") + kAxisNames[j] + "_pu", Type::kReal, Causality::kOutput,
                           Variability::kDiscrete, "pu",
                           std::string("sensor ") + kAxisNames[j] + " position as the ADC delivers it (after the "
                               "sensor filter, noise and the ADC's quantisation), " + pos +
                               "; the controller FMU's input",
                           0.0, ""});
    for (int j = 0; j < kAxes; ++j)
      sensor_m_[j] = add({std::string("sensor_") + kAxisNames[j] + "_m", Type::kReal, Causality::kOutput,
                          Variability::kDiscrete, "m",
                          std::string("the same ADC value in metres (sensor_") + kAxisNames[j] + "_pu x " +
                              fixed(pm.position_base_m * 1e6, 3) + " um)",
                          0.0, ""});
    for (int j = 0; j < kAxes; ++j)
      adc_word_[j] = add({std::string("adc_word_") + kAxisNames[j], Type::kInteger, Causality::kOutput,
                          Variability::kDiscrete, "",
                          std::string("the ADC word of sensor ") + kAxisNames[j] + ", signed 24-bit Q1.22 (2^-22 pu)",
                          0.0, ""});
    for (int j = 0; j < kAxes; ++j)
      filtered_pu_[j] = add({std::string("sensor_") + kAxisNames[j] + "_filtered_pu", Type::kReal, Causality::kOutput,
                             Variability::kContinuous, "pu",
                             std::string("sensor ") + kAxisNames[j] + " position after the sensor filter, noise-free, "
                                 "before the ADC (hil_bench's CSV column sensor_position_pu), " + pos,
                             0.0, ""});
    for (int j = 0; j < kAxes; ++j)
      bearing_m_[j] = add({std::string("bearing_") + kAxisNames[j] + "_m", Type::kReal, Causality::kOutput,
                           Variability::kContinuous, "m",
                           std::string("rotor displacement at bearing axis ") + kAxisNames[j], 0.0, ""});
    for (int j = 0; j < kAxes; ++j)
      coil_current_[j] = add({std::string("coil_current_") + kAxisNames[j] + "_a", Type::kReal, Causality::kOutput,
                              Variability::kContinuous, "A",
                              std::string("control current i_m of bearing axis ") + kAxisNames[j] +
                                  " (the bias current excluded)",
                              0.0, ""});
  }

  PlantUnit(const PlantUnit& o) : Unit(o), model_dir_(o.model_dir_), bundle_(o.bundle_), run_bundle_(o.run_bundle_),
      plant_model_(o.plant_model_), seed_(o.seed_), noise_(o.noise_), touchdown_(o.touchdown_), speed_(o.speed_),
      step_clocks_(o.step_clocks_), step_method_(o.step_method_), held_(o.held_), pending_(o.pending_) {
    for (int a = 0; a < 2; ++a) {
      disturbance_n_[a] = o.disturbance_n_[a];
      disturbance_pu_[a] = o.disturbance_pu_[a];
    }
    for (int j = 0; j < kAxes; ++j) {
      command_pu_[j] = o.command_pu_[j];
      command_clock_[j] = o.command_clock_[j];
      sensor_pu_[j] = o.sensor_pu_[j];
      sensor_m_[j] = o.sensor_m_[j];
      adc_word_[j] = o.adc_word_[j];
      filtered_pu_[j] = o.filtered_pu_[j];
      bearing_m_[j] = o.bearing_m_[j];
      coil_current_[j] = o.coil_current_[j];
    }
    if (o.plant_) plant_ = std::make_unique<plant::Plant>(*o.plant_);
  }

  std::unique_ptr<Unit> clone() const override { return std::make_unique<PlantUnit>(*this); }

  void initialize(double start_time_s) override {
    if (whole_clocks(start_time_s, "start time") != 0)
      throw std::invalid_argument("start time " + number(start_time_s) + " s: the plant starts at rest at t = 0");
    const std::string which = text(plant_model_);
    if (which != "reduced" && which != "full")
      throw std::invalid_argument("plant_model " + which + ": must be reduced or full");
    run_bundle_ = which == "full" ? model::ModelBundle::load(model_dir_, "plant_full.json") : bundle_;
    const plant::PlantModel& pm = run_bundle_->plant();
    plant::PlantOptions po = pm.defaults;
    const double seed = value(seed_);
    if (seed < 0) throw std::invalid_argument("seed " + number(seed) + ": must be >= 0");
    po.seed = static_cast<uint64_t>(seed);
    if (value(noise_) == 0.0) po.process_force_std_n = po.measurement_std_m = 0.0;
    po.touchdown = value(touchdown_) != 0.0;
    po.speed_rpm = value(speed_);
    if (!std::isfinite(po.speed_rpm)) throw std::invalid_argument("speed: must be finite");
    po.step_clocks = static_cast<int>(value(step_clocks_));
    if (po.step_clocks <= 0 || contract::kSampleClocks % static_cast<uint64_t>(po.step_clocks) != 0)
      throw std::invalid_argument("step_clocks " + std::to_string(po.step_clocks) + ": must be > 0 and divide the 5000-clock sample");
    if (!plant::parse_step_method(text(step_method_), &po.step_method))
      throw std::invalid_argument("step_method " + text(step_method_) + ": must be rk4 or transition");
    plant_ = std::make_unique<plant::Plant>(pm, po);  // std::invalid_argument naming the option
    publish();
  }

  void step(double t_s, double h_s) override {
    const auto p = static_cast<uint64_t>(plant_->step_clocks());
    const auto [t, h] = step_clocks(t_s, h_s, plant_->clock(), p, "the plant",
                                    "the plant's " + std::to_string(p) + "-clock integration steps");
    std::vector<Command> commands;  // every input checked before any takes effect
    for (int j = 0; j < kAxes; ++j) {
      const std::string axis = kAxisNames[j];
      const double c = value(command_clock_[j]);
      if (c < -1 || c > static_cast<double>(h))
        throw std::invalid_argument("current_command_clock_" + axis + " " + number(c) +
                                    ": must be -1 (not written) or 0 .. the step's " + std::to_string(h) + " clocks");
      const uint64_t at = c <= 0 ? 0 : (static_cast<uint64_t>(c) + p - 1) / p * p;
      const auto word =
          static_cast<int32_t>(fx::word_of_pu(value(command_pu_[j]), ("current_command_" + axis + "_pu").c_str()));
      commands.push_back({t + at, j, word});
    }
    const double base = run_bundle_->plant().force_base_n;
    for (int a = 0; a < 2; ++a)
      if (!std::isfinite(value(disturbance_n_[a])) || !std::isfinite(value(disturbance_pu_[a])))
        throw std::invalid_argument(std::string("disturbance_") + (a == 0 ? "x" : "y") +
                                    "_n / _pu: the disturbance force must be finite");
    pending_.insert(pending_.end(), commands.begin(), commands.end());
    plant_->set_disturbance_n(value(disturbance_n_[0]) + value(disturbance_pu_[0]) * base,
                              value(disturbance_n_[1]) + value(disturbance_pu_[1]) * base);
    while (plant_->clock() < t + h) {
      bool changed = false;
      for (auto it = pending_.begin(); it != pending_.end();) {  // in the order given: a channel's older first
        if (it->clock <= plant_->clock()) {
          held_[static_cast<size_t>(it->channel)] = it->word;
          it = pending_.erase(it);
          changed = true;
        } else {
          ++it;
        }
      }
      if (changed) plant_->set_current_reference_words(held_);
      plant_->step();
    }
    publish();
  }

 private:
  struct Command {
    uint64_t clock;
    int channel;
    int32_t word;
  };

  void publish() {
    const plant::PlantModel& pm = run_bundle_->plant();
    for (int j = 0; j < kAxes; ++j) {
      const int32_t word = plant_->adc_words()[static_cast<size_t>(j)];
      set_value(adc_word_[j], word);
      set_value(sensor_pu_[j], fx::pu_of_word(word));
      set_value(sensor_m_[j], fx::pu_of_word(word) * pm.position_base_m);
      set_value(filtered_pu_[j], plant_->sensor_displacement_m()[static_cast<size_t>(j)] / pm.position_base_m);
      set_value(bearing_m_[j], plant_->bearing_displacement_m()[static_cast<size_t>(j)]);
      set_value(coil_current_[j], plant_->coil_current_a()[static_cast<size_t>(j)]);
    }
  }

  std::string model_dir_;
  std::shared_ptr<const model::ModelBundle> bundle_, run_bundle_;
  unsigned plant_model_, seed_, noise_, touchdown_, speed_, step_clocks_, step_method_, disturbance_n_[2], disturbance_pu_[2];
  unsigned command_pu_[kAxes], command_clock_[kAxes], sensor_pu_[kAxes], sensor_m_[kAxes], adc_word_[kAxes],
      filtered_pu_[kAxes], bearing_m_[kAxes], coil_current_[kAxes];
  std::unique_ptr<plant::Plant> plant_;
  plant::Words held_{};
  std::vector<Command> pending_;  // commands not yet due, in the order they came
};

}  // namespace

const UnitInfo& unit_info() {
  static const UnitInfo info{
      "amb_plant",
      "amb-hil: the nonlinear flexible-rotor plant of the active magnetic bearing bench (host/plant), with its "
      "integration step inside; steps of whole integration steps",
      true,   // fmi2GetFMUstate / SetFMUstate: a copy of the plant
      50e-6, 0.01};
  return info;
}

std::unique_ptr<Unit> make_unit(const std::string& resources_dir) {
  return std::make_unique<PlantUnit>(resources_dir);
}

}  // namespace amb::fmi
