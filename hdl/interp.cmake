# Force-field interpolators (section VI-A, Table III): interp_bilinear (sum of areas) and
# interp_quadratic (2nd-order surfaces), with their sub-modules.
#  - hdl_lint_interp: verilator --lint-only -Wall and iverilog -g2012 -Wall on both tops
#  - hdl_resources_interp: Yosys synth_xilinx -family xc2vp of both tops with the generated
#    tables (run in build/model, where the tops' default TABLE_DIR points) -> build/reports/yosys/
#  - hdl_gates_interp: those resources, the HDL latency counters and the Verilated force error
#    over the dense operating grid -> build/reports/hdl_gates.d/interp.json (merged by hdl_gates)
# Sources: AMB_HDL_INTERP_BILINEAR, AMB_HDL_INTERP_QUADRATIC (cmake/HdlSources.cmake).
set(AMB_INTERP_CHECK "${CMAKE_SOURCE_DIR}/tests/hdl_interp/check_interp_hdl.py")

add_custom_target(hdl_lint_interp
  COMMAND ${AMB_PYTHON} "${AMB_INTERP_CHECK}" --tool verilator --hdl "${AMB_HDL_DIR}"
  COMMAND ${AMB_PYTHON} "${AMB_INTERP_CHECK}" --tool iverilog --hdl "${AMB_HDL_DIR}"
  COMMENT "hdl: lint and Icarus compile of the interpolators"
  VERBATIM)

set(AMB_INTERP_RESOURCE_FILES "")
set(AMB_INTERP_RESOURCE_ARGS "")
foreach(method bilinear quadratic)
  string(TOUPPER "${method}" upper)
  set(out "${AMB_REPORT_DIR}/yosys/interp_${method}.json")
  add_custom_command(
    OUTPUT "${out}"
    COMMAND ${AMB_PYTHON} "${CMAKE_SOURCE_DIR}/scripts/yosys_resources.py" --top interp_${method}
            --out "${out}" ${AMB_HDL_INTERP_${upper}}
    DEPENDS ${AMB_HDL_INTERP_${upper}} "${CMAKE_SOURCE_DIR}/scripts/yosys_resources.py"
            "${AMB_MODEL_DIR}/manifest.json"
    WORKING_DIRECTORY "${AMB_MODEL_DIR}"
    COMMENT "yosys: interp_${method} (synth_xilinx -family xc2vp)"
    VERBATIM)
  list(APPEND AMB_INTERP_RESOURCE_FILES "${out}")
  list(APPEND AMB_INTERP_RESOURCE_ARGS --resources "interp_${method}=${out}")
endforeach()
add_custom_target(hdl_resources_interp DEPENDS ${AMB_INTERP_RESOURCE_FILES})
add_dependencies(hdl_resources_interp model)

set(AMB_INTERP_GATES "${AMB_REPORT_DIR}/hdl_gates.d/interp.json")
set(AMB_INTERP_GATES_SCRIPT "${CMAKE_SOURCE_DIR}/tests/hdl_interp/write_interp_gates.py")
add_custom_command(
  OUTPUT "${AMB_INTERP_GATES}"
  COMMAND ${CMAKE_COMMAND} -E env PYTHONDONTWRITEBYTECODE=1
          ${AMB_PYTHON} "${AMB_INTERP_GATES_SCRIPT}" --bench $<TARGET_FILE:interp_bench>
          --model-dir "${AMB_MODEL_DIR}" ${AMB_INTERP_RESOURCE_ARGS} --out "${AMB_INTERP_GATES}"
  DEPENDS interp_bench ${AMB_INTERP_RESOURCE_FILES} "${AMB_MODEL_DIR}/manifest.json" "${AMB_INTERP_GATES_SCRIPT}"
  WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}"
  COMMENT "hdl gates: interpolators part (latency, force error, resources)"
  VERBATIM)
add_custom_target(hdl_gates_interp DEPENDS "${AMB_INTERP_GATES}")
add_dependencies(hdl_gates_interp model interp_bench)
set_property(GLOBAL APPEND PROPERTY AMB_HDL_GATE_PARTS hdl_gates_interp)
