# Verilated controller: amb_controller with one MAC lane, two 4096-word program banks (PROG_DEPTH,
# amb_controller's default: config/hardware.toml mac_engine.controller_program_depth / LANES) and
# either interpolator (classes Vamb_controller_sum_of_areas and Vamb_controller_quadratic), FST
# tracing compiled in (off unless asked), and the thin wrapper
# verilator/amb_controller_model.{h,cpp} (library amb_v_amb_controller).
# The program RAM starts empty: the wrapper loads a program image in memory (model::ControllerProgram,
# host/model reads build/model/controller/<variant>/lanes1) at run time through the second port
# (into the shadow bank, then a swap), so swapping the variant needs no rebuild. The interpolator tables
# are read at construction from build/model/interp (or a folder given at run time).
# Sources: AMB_HDL_AMB_CONTROLLER (cmake/HdlSources.cmake).
set(AMB_CONTROLLER_TABLES "${AMB_MODEL_DIR}/interp")

add_library(amb_v_amb_controller STATIC "${CMAKE_CURRENT_LIST_DIR}/amb_controller_model.cpp")
foreach(method sum_of_areas quadratic)
  if(method STREQUAL "quadratic")
    set(quadratic 1)
  else()
    set(quadratic 0)
  endif()
  verilate(amb_v_amb_controller
    SOURCES ${AMB_HDL_AMB_CONTROLLER}
    TOP_MODULE amb_controller
    PREFIX Vamb_controller_${method}
    TRACE_FST
    VERILATOR_ARGS -Wall -GLANES=1 -GINTERP_QUADRATIC=${quadratic}
                   "-GBILINEAR_TABLE_DIR=\"${AMB_CONTROLLER_TABLES}/bilinear\""
                   "-GQUADRATIC_TABLE_DIR=\"${AMB_CONTROLLER_TABLES}/quadratic\"")
endforeach()
# The speed build: four MAC lanes, sum of areas (AmbControllerModel::Options::lanes = 4,
# hil_bench --lanes 4). Same HDL, same ports but the program address: each lane holds a quarter of
# the bank (1024 words); the programs come from .../lanes4.
verilate(amb_v_amb_controller
  SOURCES ${AMB_HDL_AMB_CONTROLLER}
  TOP_MODULE amb_controller
  PREFIX Vamb_controller_sum_of_areas_lanes4
  TRACE_FST
  VERILATOR_ARGS -Wall -GLANES=4 -GINTERP_QUADRATIC=0
                 "-GBILINEAR_TABLE_DIR=\"${AMB_CONTROLLER_TABLES}/bilinear\""
                 "-GQUADRATIC_TABLE_DIR=\"${AMB_CONTROLLER_TABLES}/quadratic\"")
target_include_directories(amb_v_amb_controller PUBLIC "${CMAKE_CURRENT_LIST_DIR}")
target_link_libraries(amb_v_amb_controller PUBLIC amb_golden amb_model)
set_target_properties(amb_v_amb_controller PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The tables are read when a model is constructed; they come from `gen build` (target model), so
# the library waits for it.
add_dependencies(amb_v_amb_controller model)
