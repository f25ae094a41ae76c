// libFuzzer target: build/model/bench_plant.json through amb::model::load_plant_model.
#include "fuzz_common.h"
#include "model/plant_model.h"
#include "plant/model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto& dir = amb::fuzz::scratch({"plant.json", "force_field.json", "bench_plant.json"});
  const auto path = dir / "bench_plant.json";
  amb::fuzz::write_file(path, data, size);
  amb::fuzz::expect_accept_or_refuse<amb::model::ModelError>(path, [&] { amb::model::load_plant_model(dir.string()); });
  return 0;
}
