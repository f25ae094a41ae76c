// libFuzzer target: a MAC engine program image (build/model/plant_emulator/lanes1/prog_lane0.memh,
// 1024 words of 46 bits) through amb::golden::MacEngineModel::load_program_memh.
#include <stdexcept>

#include "fuzz_common.h"
#include "golden/mac_engine_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto& dir = amb::fuzz::scratch({"plant_emulator/lanes1/prog_lane0.memh"});
  const auto path = dir / "plant_emulator/lanes1/prog_lane0.memh";
  amb::fuzz::write_file(path, data, size);
  amb::fuzz::expect_accept_or_refuse<std::runtime_error>(path, [&] {
    amb::golden::MacEngineModel m(amb::golden::MacLayout{1, 1024, 7});
    m.load_program_memh(0, path.string());
  });
  return 0;
}
