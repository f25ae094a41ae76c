# The FPGA controller (sections V-VI): amb_controller with amb_sample_timer, amb_compensation, the
# MAC engine and the interpolators.
#  - hdl_lint_controller: verilator --lint-only -Wall and iverilog -g2012 -Wall of every top and
#    parameter set (tests/hdl_controller/check_controller_hdl.py; ctest hdl.lint.controller)
#  - hdl_resources_controller: Yosys synth_xilinx -family xc2vp of amb_controller (1 lane, two
#    4096-word program banks, sum-of-areas interpolator with the generated tables; run in build/model, where
#    the tables' default folder points) -> build/reports/yosys/amb_controller.json
#  - controller_gates_hdl: the per-variant figures measured on the Verilated controller
#    (tests/hdl_controller/controller_gates_measure) and the resources
#    -> build/reports/controller_gates.d/hdl.json (merged by `controller_gates`)
# Sources: AMB_HDL_AMB_CONTROLLER (cmake/HdlSources.cmake).
set(AMB_CONTROLLER_CHECK "${CMAKE_SOURCE_DIR}/tests/hdl_controller/check_controller_hdl.py")

add_custom_target(hdl_lint_controller
  COMMAND ${AMB_PYTHON} "${AMB_CONTROLLER_CHECK}" --tool verilator --hdl "${AMB_HDL_DIR}"
  COMMAND ${AMB_PYTHON} "${AMB_CONTROLLER_CHECK}" --tool iverilog --hdl "${AMB_HDL_DIR}"
  COMMENT "hdl: lint and Icarus compile of the controller tops"
  VERBATIM)

set(AMB_CONTROLLER_RESOURCES "${AMB_REPORT_DIR}/yosys/amb_controller.json")
add_custom_command(
  OUTPUT "${AMB_CONTROLLER_RESOURCES}"
  COMMAND ${AMB_PYTHON} "${CMAKE_SOURCE_DIR}/scripts/yosys_resources.py" --top amb_controller
          --out "${AMB_CONTROLLER_RESOURCES}" ${AMB_HDL_AMB_CONTROLLER}
  DEPENDS ${AMB_HDL_AMB_CONTROLLER} "${CMAKE_SOURCE_DIR}/scripts/yosys_resources.py" "${AMB_MODEL_DIR}/manifest.json"
  WORKING_DIRECTORY "${AMB_MODEL_DIR}"
  COMMENT "yosys: amb_controller (synth_xilinx -family xc2vp)"
  VERBATIM)
add_custom_target(hdl_resources_controller DEPENDS "${AMB_CONTROLLER_RESOURCES}")
add_dependencies(hdl_resources_controller model)

# The control developer's part (controller_gates.d/design.json) was not there when this part was
# written, so this part also carries closed_loop_stable and min_flexible_mode_damping, copied from
# the "analysis" of build/model/controller.json (--design-keys). Drop the flag once design.json
# provides them (merge_gates.py refuses one key with two different values).
set(AMB_CONTROLLER_GATES "${AMB_REPORT_DIR}/controller_gates.d/hdl.json")
add_custom_command(
  OUTPUT "${AMB_CONTROLLER_GATES}"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${AMB_REPORT_DIR}/controller_gates.d"
  COMMAND $<TARGET_FILE:controller_gates_measure> --out "${AMB_CONTROLLER_GATES}" --design-keys
          --resources "amb_controller=${AMB_CONTROLLER_RESOURCES}"
  DEPENDS controller_gates_measure "${AMB_CONTROLLER_RESOURCES}" "${AMB_MODEL_DIR}/manifest.json"
  COMMENT "controller gates: HDL part (budget, latency, HDL vs float, resources)"
  VERBATIM)
add_custom_target(controller_gates_hdl DEPENDS "${AMB_CONTROLLER_GATES}")
add_dependencies(controller_gates_hdl model controller_gates_measure hdl_resources_controller)
set_property(GLOBAL APPEND PROPERTY AMB_CONTROLLER_GATE_PARTS controller_gates_hdl)
