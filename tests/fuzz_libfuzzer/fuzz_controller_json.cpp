// libFuzzer target: build/model/controller.json through amb::controller::variant_names and
// FloatController::load of every variant it names (both inverse tables for a compensated one).
#include "controller/float_controller.h"
#include "fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace c = amb::controller;
  const auto& dir = amb::fuzz::scratch({"controller.json", "actuator.json"});
  const auto path = dir / "controller.json";
  amb::fuzz::write_file(path, data, size);
  amb::fuzz::expect_accept_or_refuse<amb::model::ModelError>(path, [&] {
    for (const std::string& v : c::variant_names(path.string())) {
      c::FloatController::load(dir.string(), v, c::InverseMethod::kSumOfAreas);
      c::FloatController::load(dir.string(), v, c::InverseMethod::kQuadratic);
    }
  });
  return 0;
}
