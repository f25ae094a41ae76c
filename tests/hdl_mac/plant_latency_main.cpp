// plant_latency --out FILE.json: one ZOH update of the Verilated plant emulator with 1, 2 and 4
// lanes, measured by the HDL clock counter (update_clocks_o), for the gate report
// (hdl_gates_mac -> build/reports/hdl_gates.d/mac.json).
#include <cstdio>
#include <exception>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "plant_emulator_model.h"

int main(int argc, char** argv) {
  if (argc != 3 || std::string(argv[1]) != "--out") {
    std::fprintf(stderr, "usage: plant_latency --out FILE.json\n");
    return 2;
  }
  try {
    nlohmann::json clocks, predicted, outputs_ready, lane_lengths, padding;
    int nonzeros = -1, overhead = -1;
    for (int lanes : {1, 2, 4}) {
      amb::verilated::PlantEmulatorModel emu(
          amb::model::read_plant_program(amb::verilated::PlantEmulatorModel::image_dir(lanes), lanes));
      for (int i = 0; i < emu.n_states(); ++i) emu.set_state(i, 0.01 * (i % 5 - 2));
      for (int i = 0; i < emu.n_inputs(); ++i) emu.set_input(i, 0.1);
      const auto u = emu.update();
      if (u.conflict) throw std::runtime_error("write-back conflict in the plant program");
      const auto& info = emu.program();
      if (nonzeros >= 0 && info.nonzero_coefficients != nonzeros)
        throw std::runtime_error("images of different lane counts hold different plants: rebuild the model");
      nonzeros = info.nonzero_coefficients;
      overhead = info.pipeline_overhead;
      const std::string key = std::to_string(lanes);
      clocks[key] = u.clocks;
      predicted[key] = info.clocks_predicted;
      outputs_ready[key] = u.outputs_ready_clock;
      lane_lengths[key] = info.lane_lengths;
      padding[key] = info.padding;
      std::printf("plant_latency: %d lane(s): %d clocks (predicted %d), outputs ready at %d\n", lanes, u.clocks,
                  info.clocks_predicted, u.outputs_ready_clock);
    }
    nlohmann::json out = {{"plant_update_cycles", clocks},
                          {"plant_update_cycles_predicted", predicted},
                          {"plant_outputs_ready_cycle", outputs_ready},
                          {"plant_lane_lengths", lane_lengths},
                          {"plant_padding", padding},
                          {"plant_nonzero_coefficients", nonzeros},
                          {"plant_pipeline_overhead", overhead}};
    std::ofstream f(argv[2]);
    f << out.dump(1) << "\n";
    if (!f) throw std::runtime_error(std::string(argv[2]) + ": cannot write");
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "plant_latency: %s\n", e.what());
    return 1;
  }
}
