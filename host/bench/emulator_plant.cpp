#include "bench/emulator_plant.h"

#include <fstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "golden/fixed_point.h"
#include "golden/mac_engine_model.h"
#include "golden/plant_emulator_nonlinear_model.h"
#include "model/model_error.h"

namespace amb::bench {

namespace {
int first_index(const std::vector<std::string>& names, const std::string& prefix, const std::string& file) {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i].rfind(prefix, 0) == 0) return static_cast<int>(i);
  throw std::runtime_error(file + ": the emulator has no output " + prefix + "* (rebuild the model target)");
}
constexpr const char* kRebuild = "run `cmake --build build --target model`";

nlohmann::json read_description(const std::string& emulator_dir) {
  const std::string file = emulator_dir + "/emulator.json";
  std::ifstream in(file);
  if (!in) throw model::ModelError(file, "<file>", "missing", kRebuild);
  return nlohmann::json::parse(in);
}
}  // namespace

std::vector<double> emulator_speeds_rpm(const std::string& emulator_dir) {
  const nlohmann::json j = read_description(emulator_dir);
  if (!j.contains("speeds"))
    throw model::ModelError(emulator_dir + "/emulator.json", "speeds", "missing (a model from before the program set)", kRebuild);
  std::vector<double> speeds;
  for (const auto& e : j.at("speeds")) speeds.push_back(e.at("speed_rpm").get<double>());
  return speeds;
}

EmulatorPlant::EmulatorPlant(HdlLoop& loop, const plant::PlantModel& model, int step_clocks,
                             const std::string& emulator_dir, bool noise, uint64_t seed, double speed_rpm)
    : loop_(loop),
      step_clocks_(step_clocks),
      speed_rpm_(speed_rpm),
      position_base_m_(model.position_base_m),
      current_base_a_(model.current_base_a),
      force_base_n_(model.force_base_n) {
  const std::string file = emulator_dir + "/emulator.json";
  const nlohmann::json j = read_description(emulator_dir);
  if (j.at("update_clocks").get<int>() != step_clocks)
    throw std::runtime_error("--plant emulator: the plant step must be the emulator's update period of " +
                             std::to_string(j.at("update_clocks").get<int>()) + " clocks (drop --plant-step)");
  const nlohmann::json* at_speed = nullptr;
  for (const auto& e : j.at("speeds"))
    if (e.at("speed_rpm").get<double>() == speed_rpm) at_speed = &e;
  if (!at_speed)
    throw model::ModelError(file, "speeds", "no emulator program at " + std::to_string(speed_rpm) + " rpm",
                            "give a speed of config/controller.toml [schedule] speeds_rpm");
  const std::string program_dir = emulator_dir + "/" + at_speed->at("folder").get<std::string>();
  std::ifstream program_in(program_dir + "/program.json");
  if (!program_in) throw model::ModelError(program_dir + "/program.json", "<file>", "missing", kRebuild);
  const auto names = nlohmann::json::parse(program_in).at("outputs").get<std::vector<std::string>>();
  sensor_ = first_index(names, "x_m.", file);
  current_ = first_index(names, "i_m.", file);
  bearing_ = first_index(names, "x_b.", file);
  modal_ = first_index(names, "p.", file);
  modes_ = static_cast<int>(names.size()) - modal_;
  dac_bits_ = j.at("dac").at("bits").get<int>();
  dac_shift_ = j.at("dac").at("shift").get<int>();
  if (modes_ != model.n_modes)
    throw std::runtime_error(file + ": the emulator has " + std::to_string(modes_) + " modes, the plant model " +
                             std::to_string(model.n_modes) + " (--plant emulator runs plant.json's model)");
  verilated::AmbControllerModel& m = loop_.model();
  // the program at the rotor's speed through the emulator's program port, one word a clock, before
  // the controller starts (the image the build baked in is overwritten: --model's folder counts),
  // and the unbalance states' start (the rotor angle 0) through its variable port
  const int lanes = j.at("lanes").get<int>();
  for (int lane = 0; lane < lanes; ++lane) {
    const std::string memh = program_dir + "/prog_lane" + std::to_string(lane) + ".memh";
    const std::vector<uint64_t> words = golden::read_memh(memh, contract::kInstructionBits, contract::kPlantProgramDepth);
    for (int a = 0; a < contract::kPlantProgramDepth; ++a) m.write_emulator_program_word(lane, a, words[static_cast<size_t>(a)]);
  }
  if (at_speed->contains("unbalance_oscillator")) {
    const nlohmann::json& osc = at_speed->at("unbalance_oscillator");
    const auto addresses = osc.at("addresses").get<std::vector<int>>();
    const auto start = osc.at("start_pu").get<std::vector<double>>();
    for (size_t k = 0; k < addresses.size() && k < start.size(); ++k)
      m.set_emulator_state_word(addresses[k], fx::word_of_pu(start[k], "--plant emulator unbalance state"));
  }
  m.set_emulator_noise(noise);
  m.load_emulator_seed(static_cast<uint32_t>(seed ^ (seed >> 32)));
}

void EmulatorPlant::step(plant::ExternalReadout& out) {
  loop_.run_ahead(static_cast<uint64_t>(step_clocks_ - 1));
  const verilated::AmbControllerModel& m = loop_.model();
  auto value = [&m](int index) { return fx::pu_of_word(m.emulator_output_word(index)); };
  for (int a = 0; a < 4; ++a) {
    const auto k = static_cast<size_t>(a);
    out.sensor_m[k] = value(sensor_ + a) * position_base_m_;
    out.coil_current_a[k] = value(current_ + a) * current_base_a_;
    out.bearing_m[k] = value(bearing_ + a) * position_base_m_;
    out.adc_words[k] = static_cast<int32_t>(m.emulator_adc_word(a));
    out.measured_m[k] = fx::pu_of_word(out.adc_words[k]) * position_base_m_;   // after the ADC
  }
  out.modal_m.resize(static_cast<size_t>(modes_));
  for (int k = 0; k < modes_; ++k) out.modal_m[static_cast<size_t>(k)] = value(modal_ + k) * position_base_m_;
}

void EmulatorPlant::set_disturbance_n(double force_x_n, double force_y_n) {
  verilated::AmbControllerModel& m = loop_.model();
  m.set_emulator_disturbance_word(0, fx::word_of_pu(force_x_n / force_base_n_, "--plant emulator disturbance"));
  m.set_emulator_disturbance_word(1, fx::word_of_pu(force_y_n / force_base_n_, "--plant emulator disturbance"));
}

void EmulatorPlant::set_speed_rpm(double speed_rpm) {
  if (speed_rpm != speed_rpm_)
    throw std::runtime_error("--plant emulator: the emulator runs its program at " + std::to_string(speed_rpm_) +
                             " rpm; a change of speed in the run (" + std::to_string(speed_rpm) + " rpm) is not supported");
}

uint64_t EmulatorPlant::updates() const { return loop_.model().emulator_updates(); }

int64_t DacGridExcitation::word(int channel, uint64_t sample) const {
  const int64_t w = fx::word_of_pu(source_.current_a(channel, sample) / base_a_, "--plant emulator excitation");
  return golden::PlantEmulatorNonlinearModel::convert(w, bits_, shift_, nullptr);
}

double DacGridExcitation::current_a(int channel, uint64_t sample) const {
  return fx::pu_of_word(word(channel, sample)) * base_a_;
}

const ExcitationSource* EmulatorPlant::excite(const ExcitationSource& source) {
  excitation_ = std::make_unique<DacGridExcitation>(source, current_base_a_, dac_bits_, dac_shift_);
  const DacGridExcitation* grid = excitation_.get();
  loop_.set_excitation_words([grid](int channel, uint64_t sample) { return grid->word(channel, sample); });
  return grid;
}

}  // namespace amb::bench
