// libFuzzer target: the inverse tables of build/model/actuator.json (sum of areas and quadratic
// surfaces) through amb::controller::InverseTable::load.
#include "controller/float_controller.h"
#include "fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace c = amb::controller;
  const auto& dir = amb::fuzz::scratch({"actuator.json"});
  const auto path = dir / "actuator.json";
  amb::fuzz::write_file(path, data, size);
  amb::fuzz::expect_accept_or_refuse<amb::model::ModelError>(path, [&] {
    c::InverseTable::load(path.string(), c::InverseMethod::kSumOfAreas);
    c::InverseTable::load(path.string(), c::InverseMethod::kQuadratic);
  });
  return 0;
}
