# Verilated nonlinear plant emulator (hdl/plant_emulator_nonlinear.sv, docs/plant_emulator.md):
# amb_v_plant_emulator_nonlinear, class Vplant_emulator_nonlinear, 4 lanes, reading the program and
# the forward force table of build/model/plant_emulator_nonlinear/ at construction ($readmemh).
# Its converter, delay and noise parameters are AMB_EMULATOR_NL_PARAMS (cmake/EmulatorParameters.cmake;
# emulator.json holds the same numbers for the C++ side, and
# tests/hdl_mac/test_plant_emulator_nonlinear.cpp checks they agree).
# Sources: AMB_HDL_PLANT_EMULATOR_NONLINEAR (hdl/sources.json).
add_library(amb_v_plant_emulator_nonlinear STATIC)
verilate(amb_v_plant_emulator_nonlinear
  SOURCES ${AMB_HDL_PLANT_EMULATOR_NONLINEAR}
  TOP_MODULE plant_emulator_nonlinear
  PREFIX Vplant_emulator_nonlinear
  VERILATOR_ARGS -Wall ${AMB_EMULATOR_NL_PARAMS}
                 "-GIMAGE_DIR=\"${AMB_EMULATOR_NL_DIR}/lanes4\"" "-GTABLE_DIR=\"${AMB_EMULATOR_NL_DIR}/table\"")
target_compile_definitions(amb_v_plant_emulator_nonlinear INTERFACE AMB_EMULATOR_NL_DIR="${AMB_EMULATOR_NL_DIR}")
set_target_properties(amb_v_plant_emulator_nonlinear PROPERTIES POSITION_INDEPENDENT_CODE ON)
add_dependencies(amb_v_plant_emulator_nonlinear model)

# The closed chip hdl/hil_top.sv (controller + this emulator, one clock), class Vhil_top in the
# controller's wrapper library (AmbControllerModel::Options::emulator): amb_controller's build
# parameters (1 lane, sum of areas, the tables of build/model/interp) and the emulator's above. Here,
# not in amb_controller.cmake, because it needs AMB_CONTROLLER_TABLES (this file runs later).
verilate(amb_v_amb_controller
  SOURCES ${AMB_HDL_HIL_TOP}
  TOP_MODULE hil_top
  PREFIX Vhil_top
  TRACE_FST
  VERILATOR_ARGS -Wall -GLANES=1 -GINTERP_QUADRATIC=0 ${AMB_EMULATOR_NL_PARAMS}
                 "-GBILINEAR_TABLE_DIR=\"${AMB_CONTROLLER_TABLES}/bilinear\""
                 "-GQUADRATIC_TABLE_DIR=\"${AMB_CONTROLLER_TABLES}/quadratic\""
                 "-GEMU_IMAGE_DIR=\"${AMB_EMULATOR_NL_DIR}/lanes4\"" "-GEMU_TABLE_DIR=\"${AMB_EMULATOR_NL_DIR}/table\"")
