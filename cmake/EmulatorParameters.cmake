# The nonlinear plant emulator's HDL parameters (hdl/plant_emulator_nonlinear.sv: the modulation
# delay in updates, DAC/ADC bits and LSB shifts, noise scales) from the configs, through
# gen/plant_emulator.py (`python -m gen.plant_emulator --hdl-parameters`), at configure time:
# AMB_EMULATOR_NL_PARAMS (-GNAME=VALUE, for Verilator) and AMB_EMULATOR_NL_FLOW_PARAMS (NAME=VALUE,
# for the FPGA flow); AMB_EMULATOR_NL_DIR is where gen build writes the emulator's files.
set(AMB_EMULATOR_NL_DIR "${AMB_MODEL_DIR}/plant_emulator_nonlinear")
execute_process(
  COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${CMAKE_SOURCE_DIR} PYTHONDONTWRITEBYTECODE=1
          ${AMB_PYTHON} -m gen.plant_emulator --hdl-parameters
  WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}"
  OUTPUT_VARIABLE amb_emulator_nl_params
  ERROR_VARIABLE amb_emulator_nl_err
  RESULT_VARIABLE amb_emulator_nl_rc
  OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT amb_emulator_nl_rc EQUAL 0)
  message(FATAL_ERROR "gen.plant_emulator --hdl-parameters failed: ${amb_emulator_nl_err}")
endif()
string(REPLACE "\n" ";" AMB_EMULATOR_NL_PARAMS "${amb_emulator_nl_params}")
# the same as N=V for the FPGA flow (hdl/fpga_timing.cmake)
string(REPLACE "-G" "" AMB_EMULATOR_NL_FLOW_PARAMS "${AMB_EMULATOR_NL_PARAMS}")
set_property(DIRECTORY "${CMAKE_SOURCE_DIR}" APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             "${CMAKE_SOURCE_DIR}/config/bench_plant.toml" "${CMAKE_SOURCE_DIR}/config/actuator.toml"
             "${CMAKE_SOURCE_DIR}/config/plant.toml" "${CMAKE_SOURCE_DIR}/gen/plant_emulator.py")

