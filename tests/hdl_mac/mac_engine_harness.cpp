#include "mac_engine_harness.h"

#include "Vmac_engine_l1.h"
#include "Vmac_engine_l1_b1.h"
#include "Vmac_engine_l2.h"
#include "Vmac_engine_l4.h"

namespace amb::test {

std::unique_ptr<MacEngineDut> make_mac_engine(int lanes) {
  switch (lanes) {
    case 1: return std::make_unique<MacEngineHarness<Vmac_engine_l1>>(1);
    case 2: return std::make_unique<MacEngineHarness<Vmac_engine_l2>>(2);
    case 4: return std::make_unique<MacEngineHarness<Vmac_engine_l4>>(4);
    default: throw std::invalid_argument("make_mac_engine: lanes must be 1, 2 or 4");
  }
}

std::unique_ptr<MacEngineDut> make_mac_engine_one_bank() {
  return std::make_unique<MacEngineHarness<Vmac_engine_l1_b1>>(1);
}

}  // namespace amb::test
