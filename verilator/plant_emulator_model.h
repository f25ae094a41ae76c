// Thin C++ wrapper of the Verilated plant_emulator (hdl/plant_emulator.sv): per-unit inputs,
// states and outputs by index (names from the program, model::PlantProgram: host/model reads
// gen's program.json, the Verilated build its .memh images), one call per ZOH update; it owns the
// clock (one tick = one 10 ns clock, rising then falling edge), the VerilatedContext (unique_ptr,
// final() always called) and, when asked, an FST trace.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "amb_contract.h"
#include "golden/fixed_point.h"
#include "model/program_image.h"

namespace amb::verilated {

struct PlantUpdate {
  int clocks = 0;               // update_clocks_o: clocks from the update pulse to the last write
  int outputs_ready_clock = 0;  // clock (after the pulse) of the last output write
  int saturations = 0;          // saturated write-backs in this update
  bool conflict = false;        // sticky conflict flag after this update (must stay false)
};

class PlantEmulatorModel {
 public:
  static constexpr double kLsb = fx::kLsbPu;  // per-unit value of one variable LSB
  static constexpr int kVariableBits = contract::kVariableBits;
  static constexpr int kProgramDepth = contract::kPlantProgramDepth;     // PROG_DEPTH of the Verilated builds

  // program: the images' program.json (model::read_plant_program(image_dir(lanes), lanes)) of
  // 1, 2 or 4 lanes (a Verilated build each, which reads the words of image_dir(lanes) itself).
  // fst_path non-empty: trace every clock to it.
  explicit PlantEmulatorModel(const model::PlantProgram& program, const std::string& fst_path = "");
  ~PlantEmulatorModel();
  PlantEmulatorModel(const PlantEmulatorModel&) = delete;
  PlantEmulatorModel& operator=(const PlantEmulatorModel&) = delete;

  // Folder of the images the build of `lanes` lanes reads (build/model/plant_emulator/lanes<N>).
  static std::string image_dir(int lanes);
  int lanes() const;
  const model::PlantProgram& program() const;
  int n_states() const { return static_cast<int>(program().states.size()); }
  int n_inputs() const { return static_cast<int>(program().inputs.size()); }
  int n_outputs() const { return static_cast<int>(program().outputs.size()); }
  int input_index(const std::string& name) const;    // throws std::out_of_range with the name
  int output_index(const std::string& name) const;

  // Reset pulse: states, counters and bank back to their power-up values (variables are kept:
  // the RAM has no reset; use set_state to clear them).
  void reset();

  // u[k], x[k] (host variable port, between updates). Per-unit values are rounded to the nearest
  // word; outside [-2, 2) they throw std::out_of_range (never silently clipped). Words are taken
  // modulo 2^24 like the 24-bit port.
  void set_input_word(int i, int64_t word);
  void set_input(int i, double pu);
  void set_state_word(int i, int64_t word);
  void set_state(int i, double pu);
  int64_t state_word(int i);
  double state(int i) { return static_cast<double>(state_word(i)) * kLsb; }
  // y[k] of the last update as the output strobe delivered it.
  int64_t output_word(int i) const;
  double output(int i) const { return static_cast<double>(output_word(i)) * kLsb; }
  // y[k] read back through the variable port (the same word; for checks).
  int64_t output_word_from_ram(int i);

  // One ZOH update: y[k] = C x[k] + D u[k], x[k+1] = A x[k] + B u[k] (start, clock until done).
  PlantUpdate update();

  // Lock-step use (the caller owns the clock): start_update() asks for an update at the next clock
  // edge; tick() advances clocks, taking the output strobes as they come (output() changes as
  // y[k] is written); last_update() holds the figures once busy() has fallen again.
  void start_update();                 // throws std::logic_error while busy
  void tick(int clocks = 1);
  bool busy() const;
  const PlantUpdate& last_update() const;

  // Rewrite one instruction word of a lane (coefficient updates, e.g. over rotor speed).
  void write_program_word(int lane, int address, uint64_t word);
  uint64_t read_program_word(int lane, int address);

  uint64_t clocks() const;            // clocks since construction
  uint32_t saturation_count() const;  // since reset

  static int64_t to_word(double pu);  // nearest word, throws std::out_of_range outside [-2, 2)

  struct Core;  // the Verilated model behind (one per lane count)

 private:
  std::unique_ptr<Core> core_;
  model::PlantProgram info_;
  std::vector<int64_t> outputs_;
};

}  // namespace amb::verilated
