// The plant of `hil_bench --plant emulator` (docs/plant_emulator.md): the nonlinear HDL plant
// emulator inside the Verilated hdl/hil_top.sv, beside the controller in the same model. The
// bench's plant::Plant object stays the scheduler's view of the plant (Plant::use_external): each
// plant step clocks the chip through all but the last edge of the step (HdlLoop::run_ahead) and
// reads the emulator's outputs (sensor, coil currents, bearing displacements, modal coordinates,
// ADC words); the scheduler's run() then clocks the step's last edge, after the references of a
// sample instant were set, so the tick edge latches them as with the C++ plant. What the
// emulator models and what it leaves out: docs/plant_emulator.md.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "bench/hdl_loop.h"
#include "plant/model.h"
#include "plant/plant.h"

namespace amb::bench {

// The rotor speeds gen compiled the emulator's program at (emulator.json "speeds": the controller's
// design speeds), ascending. Throws std::runtime_error (one line) when emulator.json is missing.
std::vector<double> emulator_speeds_rpm(const std::string& emulator_dir);

// An excitation (bench/sweep.h) as the emulator's excitation port takes it (hdl/hil_top.sv
// excitation_i): each value on the DAC's grid, rounded as the DAC rounds the controller's words
// (nearest code, halves up, clipped to its range: emulator.json "dac").
class DacGridExcitation final : public ExcitationSource {
 public:
  DacGridExcitation(const ExcitationSource& source, double current_base_a, int dac_bits, int dac_shift)
      : source_(source), base_a_(current_base_a), bits_(dac_bits), shift_(dac_shift) {}
  int64_t word(int channel, uint64_t sample) const;   // the port's word: the code x 2^dac_shift
  double current_a(int channel, uint64_t sample) const override;

 private:
  const ExcitationSource& source_;
  double base_a_;
  int bits_, shift_;
};

class EmulatorPlant final : public plant::ExternalDynamics {
 public:
  // emulator_dir: build/model/plant_emulator_nonlinear. The program of `speed_rpm` (one of
  // emulator_speeds_rpm: at 0 lanes4/, else speed/<rpm>/lanes4/, with the gyroscopic terms and the
  // unbalance's two states) is written through the emulator's program port, and the unbalance
  // states through its variable port, before the first update; its program.json's output names
  // locate x_m, i_m, x_b and p. Throws std::runtime_error (one line) when a name is missing, the
  // speed has no program or the plant step is not the emulator's update period.
  EmulatorPlant(HdlLoop& loop, const plant::PlantModel& model, int step_clocks, const std::string& emulator_dir,
                bool noise, uint64_t seed, double speed_rpm);

  void step(plant::ExternalReadout& out) override;
  void set_disturbance_n(double force_x_n, double force_y_n) override;
  void set_speed_rpm(double speed_rpm) override;

  uint64_t updates() const;
  // The sweep's summing point on the chip: from now on `source`'s current of sample k for channel
  // j goes to the emulator's excitation port with that channel's DAC write of sample k
  // (HdlLoop::set_excitation_words), on the DAC's grid. Returns the same currents on that grid
  // (owned here), for Scheduler::set_excitation: the plant then records the sweep's excitation d,
  // DAC current c and their sum u as the emulator has them. `source` is not owned.
  const ExcitationSource* excite(const ExcitationSource& source);

 private:
  HdlLoop& loop_;
  int step_clocks_;
  double speed_rpm_;
  double position_base_m_, current_base_a_, force_base_n_;
  int sensor_ = 0, current_ = 0, bearing_ = 0, modal_ = 0, modes_ = 0;  // first output index of each
  int dac_bits_ = 0, dac_shift_ = 0;                                      // emulator.json "dac"
  std::unique_ptr<DacGridExcitation> excitation_;
};

}  // namespace amb::bench
