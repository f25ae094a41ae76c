# hdl/: synthesisable SystemVerilog, one module a file. Lint and resource targets live in
# hdl/*.cmake parts (each adds its own); `cmake --build build --target hdl_gates` writes
# build/reports/hdl_gates.json.
file(GLOB AMB_HDL_PARTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cmake")
foreach(part IN LISTS AMB_HDL_PARTS)
  include("${part}")
endforeach()
