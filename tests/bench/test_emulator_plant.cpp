// The emulator's variable port in the hil_top build (AmbControllerModel::set_emulator_state_word):
// the bench starts a program's unbalance states through it, so a write must land between two
// updates and be refused while one runs (docs/plant_emulator.md, "At rotor speed").
#include <cstdlib>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "amb_controller_model.h"

namespace {

std::string model_dir() {
  const char* env = std::getenv("AMB_MODEL_DIR");
  return env && *env ? env : AMB_MODEL_DIR;
}

TEST(EmulatorStateWord, WrittenBetweenUpdatesRefusedDuringOne) {
  amb::verilated::AmbControllerModel::Options o;
  o.emulator = true;
  o.table_dir = model_dir() + "/interp";
  o.emulator_table_dir = model_dir() + "/plant_emulator_nonlinear/table";
  amb::verilated::AmbControllerModel m(o);
  EXPECT_NO_THROW(m.set_emulator_state_word(40, int64_t{1} << 22));   // idle after reset
  EXPECT_THROW(m.set_emulator_state_word(-1, 0), std::out_of_range);
  m.set_enable(true);
  // hil_top's first update edge is LEAD = 60 clocks before the first update period's end (500)
  m.advance(450);
  EXPECT_EQ(m.emulator_updates(), 0u);
  EXPECT_THROW(m.set_emulator_state_word(40, 0), std::logic_error);   // the update runs
  m.advance(400);                                                     // ended (~180 clocks)
  EXPECT_EQ(m.emulator_updates(), 1u);
  EXPECT_NO_THROW(m.set_emulator_state_word(40, 0));
}

}  // namespace
