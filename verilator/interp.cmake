# The two force-field interpolators (hdl/interp_bilinear.sv, hdl/interp_quadratic.sv) as one
# library of Verilated models with their thin wrapper (interp_models.{h,cpp}): amb_v_interp.
# The tables are read at run time ($readmemh, folder given to the wrapper), so regenerating them
# needs no re-verilation.
add_library(amb_v_interp STATIC "${CMAKE_CURRENT_LIST_DIR}/interp_models.cpp")
target_include_directories(amb_v_interp PUBLIC "${CMAKE_CURRENT_LIST_DIR}")
target_compile_features(amb_v_interp PUBLIC cxx_std_17)
verilate(amb_v_interp TRACE_FST
  PREFIX Vinterp_bilinear TOP_MODULE interp_bilinear
  SOURCES ${AMB_HDL_INTERP_BILINEAR})
verilate(amb_v_interp TRACE_FST
  PREFIX Vinterp_quadratic TOP_MODULE interp_quadratic
  SOURCES ${AMB_HDL_INTERP_QUADRATIC})
