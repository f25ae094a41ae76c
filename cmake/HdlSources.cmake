# The HDL source list of each top, from hdl/sources.json (the one list; the Python tools read it
# through gen/hdl_sources.py): AMB_HDL_<TOP> (e.g. AMB_HDL_MAC_ENGINE, AMB_HDL_AMB_CONTROLLER) is
# the list of absolute paths, in the order the tools read them, the package hdl/amb_pkg.sv first.
# Every CMake user takes its top's list from here: the Verilated builds (verilator/*.cmake), the
# Yosys resource runs (hdl/*.cmake) and the FPGA flow's tops file (hdl/fpga_timing.cmake ->
# build/fpga_timing_tops.json). Adding a file to a top is one edit of hdl/sources.json.
set(AMB_HDL_DIR "${CMAKE_SOURCE_DIR}/hdl")
set(amb_hdl_sources_json "${AMB_HDL_DIR}/sources.json")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${amb_hdl_sources_json}")
file(READ "${amb_hdl_sources_json}" amb_hdl_sources)
string(JSON amb_hdl_tops ERROR_VARIABLE amb_hdl_err LENGTH "${amb_hdl_sources}" tops)
if(amb_hdl_err)
  message(FATAL_ERROR "hdl/sources.json: tops: ${amb_hdl_err} (the file lists each top's HDL files)")
endif()
math(EXPR amb_hdl_last "${amb_hdl_tops} - 1")
foreach(i RANGE ${amb_hdl_last})
  string(JSON top MEMBER "${amb_hdl_sources}" tops ${i})
  string(JSON n LENGTH "${amb_hdl_sources}" tops ${top})
  string(TOUPPER "${top}" upper)
  set(files "")
  math(EXPR last "${n} - 1")
  foreach(k RANGE ${last})
    string(JSON f GET "${amb_hdl_sources}" tops ${top} ${k})
    if(NOT EXISTS "${AMB_HDL_DIR}/${f}")
      message(FATAL_ERROR "hdl/sources.json: tops.${top}: hdl/${f} does not exist (fix the list)")
    endif()
    list(APPEND files "${AMB_HDL_DIR}/${f}")
  endforeach()
  set(AMB_HDL_${upper} ${files})
endforeach()
