# Verilated models: each verilator/<top>.cmake calls verilate() for one HDL top and builds its
# thin C++ wrapper (verilator/<top>_model.{h,cpp}) into a library amb_v_<top>.
set(AMB_HDL_DIR "${CMAKE_SOURCE_DIR}/hdl")
file(GLOB AMB_VERILATOR_PARTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cmake")
foreach(part IN LISTS AMB_VERILATOR_PARTS)
  include("${part}")
endforeach()
