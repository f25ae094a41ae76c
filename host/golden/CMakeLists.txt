# amb_golden: C++ golden models of the HDL blocks, the reference the Verilated models must match
# bit for bit. Every .cpp here joins the library; headers are included as "golden/<name>.h".
file(GLOB AMB_GOLDEN_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
if(AMB_GOLDEN_SOURCES)
  add_library(amb_golden STATIC ${AMB_GOLDEN_SOURCES})
  target_include_directories(amb_golden PUBLIC "${CMAKE_SOURCE_DIR}/host")
  target_compile_options(amb_golden PRIVATE -Wall -Wextra)
  # Position-independent: the FMUs' shared libraries (host/fmi) link it (no hot path of the bench here).
  set_target_properties(amb_golden PROPERTIES POSITION_INDEPENDENT_CODE ON)
else()
  add_library(amb_golden INTERFACE)
  target_include_directories(amb_golden INTERFACE "${CMAKE_SOURCE_DIR}/host")
endif()
