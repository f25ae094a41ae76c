# MAC engine, dual-port BRAM, plant emulator (section VI-B, Table IV):
#  - hdl_lint_mac: verilator --lint-only -Wall and iverilog -g2012 on every top / parameter set
#  - hdl_resources_mac: Yosys synth_xilinx -family xc2vp of plant_emulator (1/2/4 lanes, with the
#    plant's images), mac_engine (1 lane, one program bank: the Table IV engine) and
#    mac_engine_banks2 (1 lane, two banks: amb_controller's engine, reported) -> build/reports/yosys/*.json
#  - hdl_gates_mac: those resources plus the plant update latency measured by the Verilated HDL
#    (tests/hdl_mac/plant_latency) -> build/reports/hdl_gates.d/mac.json (merged by `hdl_gates`)
# Sources: AMB_HDL_MAC_ENGINE, AMB_HDL_PLANT_EMULATOR (cmake/HdlSources.cmake).
set(AMB_MAC_CHECK "${CMAKE_SOURCE_DIR}/tests/hdl_mac/check_hdl.py")
set(AMB_YOSYS_RESOURCES "${CMAKE_SOURCE_DIR}/scripts/yosys_resources.py")
set(AMB_MAC_YOSYS_DIR "${AMB_REPORT_DIR}/yosys")

add_custom_target(hdl_lint_mac
  COMMAND ${AMB_PYTHON} "${AMB_MAC_CHECK}" --tool verilator --hdl "${AMB_HDL_DIR}"
  COMMAND ${AMB_PYTHON} "${AMB_MAC_CHECK}" --tool iverilog --hdl "${AMB_HDL_DIR}"
  COMMENT "hdl: lint and Icarus compile of the MAC engine tops"
  VERBATIM)

set(AMB_MAC_RESOURCE_FILES "")
set(AMB_MAC_RESOURCE_ARGS "")
function(amb_mac_yosys name top)
  cmake_parse_arguments(Y "" "" "PARAMS;FILES;DEPENDS" ${ARGN})
  set(out "${AMB_MAC_YOSYS_DIR}/${name}.json")
  set(params "")
  foreach(p IN LISTS Y_PARAMS)
    list(APPEND params --param "${p}")
  endforeach()
  add_custom_command(
    OUTPUT "${out}"
    COMMAND ${AMB_PYTHON} "${AMB_YOSYS_RESOURCES}" --top ${top} --out "${out}" ${params} ${Y_FILES}
    DEPENDS ${Y_FILES} "${AMB_YOSYS_RESOURCES}" ${Y_DEPENDS}
    COMMENT "yosys: ${name} (synth_xilinx -family xc2vp)"
    VERBATIM)
  set(AMB_MAC_RESOURCE_FILES ${AMB_MAC_RESOURCE_FILES} "${out}" PARENT_SCOPE)
  set(AMB_MAC_RESOURCE_ARGS ${AMB_MAC_RESOURCE_ARGS} --resources "${name}=${out}" PARENT_SCOPE)
endfunction()

amb_mac_yosys(mac_engine mac_engine PARAMS LANES=1 FILES ${AMB_HDL_MAC_ENGINE})
# the controller's engine: two program banks (active + shadow), reported beside Table IV
amb_mac_yosys(mac_engine_banks2 mac_engine PARAMS LANES=1 PROG_BANKS=2 FILES ${AMB_HDL_MAC_ENGINE})
foreach(lanes 1 2 4)
  if(lanes EQUAL 1)
    set(name plant_emulator)   # the Table IV configuration
  else()
    set(name plant_emulator_lanes${lanes})
  endif()
  amb_mac_yosys(${name} plant_emulator
    PARAMS LANES=${lanes} "IMAGE_DIR=\"${AMB_MODEL_DIR}/plant_emulator/lanes${lanes}\""
    FILES ${AMB_HDL_PLANT_EMULATOR}
    DEPENDS "${AMB_MODEL_DIR}/manifest.json")
endforeach()
add_custom_target(hdl_resources_mac DEPENDS ${AMB_MAC_RESOURCE_FILES})
add_dependencies(hdl_resources_mac model)

# The nonlinear plant emulator (hdl/plant_emulator_nonlinear.sv, docs/plant_emulator.md): its xc2vp
# estimate beside Table IV, for the FPGA flow's report (not a Table IV gate: another model).
set(AMB_EMULATOR_NL_XC2VP "${AMB_MAC_YOSYS_DIR}/plant_emulator_nonlinear.json")
set(amb_emulator_nl_yosys_params "")
foreach(p IN LISTS AMB_EMULATOR_NL_FLOW_PARAMS)
  list(APPEND amb_emulator_nl_yosys_params --param "${p}")
endforeach()
add_custom_command(
  OUTPUT "${AMB_EMULATOR_NL_XC2VP}"
  COMMAND ${AMB_PYTHON} "${AMB_YOSYS_RESOURCES}" --top plant_emulator_nonlinear --out "${AMB_EMULATOR_NL_XC2VP}"
          ${amb_emulator_nl_yosys_params} --param "IMAGE_DIR=\"${AMB_EMULATOR_NL_DIR}/lanes4\""
          --param "TABLE_DIR=\"${AMB_EMULATOR_NL_DIR}/table\"" ${AMB_HDL_PLANT_EMULATOR_NONLINEAR}
  DEPENDS ${AMB_HDL_PLANT_EMULATOR_NONLINEAR} "${AMB_YOSYS_RESOURCES}" "${AMB_MODEL_DIR}/manifest.json"
  WORKING_DIRECTORY "${AMB_MODEL_DIR}"   # Yosys elaborates the default parameters too: interp/, plant_emulator_nonlinear/
  COMMENT "yosys: plant_emulator_nonlinear (synth_xilinx -family xc2vp)"
  VERBATIM)
add_custom_target(hdl_resources_emulator DEPENDS "${AMB_EMULATOR_NL_XC2VP}")
add_dependencies(hdl_resources_emulator model)

set(AMB_MAC_LATENCY "${AMB_REPORT_DIR}/mac_latency.json")
add_custom_command(
  OUTPUT "${AMB_MAC_LATENCY}"
  COMMAND $<TARGET_FILE:plant_latency> --out "${AMB_MAC_LATENCY}"
  DEPENDS plant_latency "${AMB_MODEL_DIR}/manifest.json"
  COMMENT "plant emulator: one ZOH update per lane count, HDL clock counter"
  VERBATIM)
set(AMB_MAC_GATES "${AMB_REPORT_DIR}/hdl_gates.d/mac.json")
add_custom_command(
  OUTPUT "${AMB_MAC_GATES}"
  COMMAND ${AMB_PYTHON} "${CMAKE_SOURCE_DIR}/tests/hdl_mac/write_mac_gates.py"
          --latency "${AMB_MAC_LATENCY}" ${AMB_MAC_RESOURCE_ARGS} --out "${AMB_MAC_GATES}"
  DEPENDS "${AMB_MAC_LATENCY}" ${AMB_MAC_RESOURCE_FILES} "${CMAKE_SOURCE_DIR}/tests/hdl_mac/write_mac_gates.py"
  COMMENT "hdl gates: MAC engine / plant emulator part"
  VERBATIM)
add_custom_target(hdl_gates_mac DEPENDS "${AMB_MAC_GATES}")
add_dependencies(hdl_gates_mac model plant_latency)
set_property(GLOBAL APPEND PROPERTY AMB_HDL_GATE_PARTS hdl_gates_mac)
