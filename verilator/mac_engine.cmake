# Verilated MAC engine (section VI-B):
#  - amb_v_mac_engine: mac_engine with 1, 2 and 4 lanes and two program banks (PROG_BANKS = 2, as
#    amb_controller uses it; classes Vmac_engine_l1/_l2/_l4), and with 1 lane and one bank (the
#    plant emulator's engine: Vmac_engine_l1_b1), empty program RAMs; the tests load programs
#    through the host port.
#  - amb_v_plant_emulator: plant_emulator with 1, 2 and 4 lanes (Vplant_emulator_l1/_l2/_l4), the
#    program images of build/model/plant_emulator/lanes<N>/ read at construction ($readmemh), and
#    the thin wrapper verilator/plant_emulator_model.{h,cpp} (FST tracing on request).
# No --threads (70-300x slower here); the C++ is built with the project's Release flags.
# Sources: AMB_HDL_MAC_ENGINE, AMB_HDL_PLANT_EMULATOR (cmake/HdlSources.cmake).
# Default --x-initial unique without +verilator+rand+reset: every unreset register starts at 0,
# deterministically (the RAMs are initialised explicitly anyway).
set(AMB_MAC_VERILATOR_ARGS -Wall)

add_library(amb_v_mac_engine STATIC)
foreach(lanes 1 2 4)
  verilate(amb_v_mac_engine
    SOURCES ${AMB_HDL_MAC_ENGINE}
    TOP_MODULE mac_engine
    PREFIX Vmac_engine_l${lanes}
    VERILATOR_ARGS ${AMB_MAC_VERILATOR_ARGS} -GLANES=${lanes} -GPROG_BANKS=2)
endforeach()
verilate(amb_v_mac_engine
  SOURCES ${AMB_HDL_MAC_ENGINE}
  TOP_MODULE mac_engine
  PREFIX Vmac_engine_l1_b1
  VERILATOR_ARGS ${AMB_MAC_VERILATOR_ARGS} -GLANES=1 -GPROG_BANKS=1)
set_target_properties(amb_v_mac_engine PROPERTIES POSITION_INDEPENDENT_CODE ON)

set(AMB_PLANT_EMULATOR_IMAGES "${AMB_MODEL_DIR}/plant_emulator")
add_library(amb_v_plant_emulator STATIC "${CMAKE_CURRENT_LIST_DIR}/plant_emulator_model.cpp")
foreach(lanes 1 2 4)
  verilate(amb_v_plant_emulator
    SOURCES ${AMB_HDL_PLANT_EMULATOR}
    TOP_MODULE plant_emulator
    PREFIX Vplant_emulator_l${lanes}
    TRACE_FST
    VERILATOR_ARGS ${AMB_MAC_VERILATOR_ARGS} -GLANES=${lanes}
                   "-GIMAGE_DIR=\"${AMB_PLANT_EMULATOR_IMAGES}/lanes${lanes}\"")
endforeach()
target_include_directories(amb_v_plant_emulator PUBLIC "${CMAKE_CURRENT_LIST_DIR}")
target_compile_definitions(amb_v_plant_emulator PRIVATE
  AMB_PLANT_EMULATOR_IMAGES="${AMB_PLANT_EMULATOR_IMAGES}")
target_link_libraries(amb_v_plant_emulator PUBLIC amb_golden amb_model)
# The images are read when a model is constructed; the model is rebuilt (and gen re-run) whenever
# a config or generator file changes, so a stale build never pairs with new images.
add_dependencies(amb_v_plant_emulator model)
set_source_files_properties("${CMAKE_CURRENT_LIST_DIR}/plant_emulator_model.cpp" PROPERTIES
  OBJECT_DEPENDS "${AMB_MODEL_DIR}/manifest.json")
