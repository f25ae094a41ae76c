# host/bench: the lock-step scheduler, scenarios, reports (library amb_bench) and the hil_bench
# command line. hil_bench is written to build/hil_bench (RUNTIME_OUTPUT_DIRECTORY below): the main
# job's command is `build/hil_bench --scenario disturbance`. Headers: "bench/<name>.h". It links the
# Verilated controller (verilator/amb_controller.cmake) and the float reference (host/controller).

add_library(amb_bench STATIC
  scheduler.cpp
  hdl_loop.cpp
  emulator_plant.cpp
  float_loop.cpp
  signals.cpp
  metrics.cpp
  modal_damping.cpp
  extensions.cpp
  output_file.cpp
  shadow.cpp
  faults.cpp
  gain_schedule.cpp
  scenario.cpp
  sweep.cpp
  iso14839.cpp
  request.cpp
  report.cpp
  run.cpp)
target_include_directories(amb_bench PUBLIC "${CMAKE_SOURCE_DIR}/host")
target_link_libraries(amb_bench PUBLIC amb_plant amb_v_amb_controller amb_controller_ref amb_lcm
                                       nlohmann_json::nlohmann_json Threads::Threads)
target_compile_options(amb_bench PRIVATE -Wall -Wextra)

add_executable(hil_bench main.cpp)
target_link_libraries(hil_bench PRIVATE amb_bench CLI11::CLI11)
target_compile_options(hil_bench PRIVATE -Wall -Wextra)
target_compile_definitions(hil_bench PRIVATE AMB_DEFAULT_MODEL_DIR="${AMB_MODEL_DIR}")
set_target_properties(hil_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
# The model artefacts are read at run time; build them with the bench.
add_dependencies(hil_bench model)

# ---- Build flags for speed (docs/speed.md). Release comes from the top CMakeLists.
# AMB_LTO: link-time optimisation (INTERPROCEDURAL_OPTIMIZATION) of the bench, the plant and the
# Verilated controller. AMB_PGO=generate: instrument them (run scripts/bench_speed.sh or
# hil_bench_speed once: the profile goes to <build>/pgo); AMB_PGO=use: rebuild with that profile.
# Neither changes a result (same code, same floating-point semantics: no -ffast-math).
option(AMB_LTO "link-time optimisation of hil_bench, the plant and the Verilated controller" OFF)
set(AMB_PGO "" CACHE STRING "profile-guided optimisation: generate | use | (empty: off)")
set_property(CACHE AMB_PGO PROPERTY STRINGS "" generate use)
# The plant, golden and float-controller libraries come from folders configured after this one:
# the flags are applied at the end of the top-level CMakeLists (cmake_language DEFER).
function(amb_apply_speed_flags)
  set(amb_speed_targets amb_v_amb_controller amb_plant amb_golden amb_controller_ref amb_bench hil_bench)
  if(AMB_LTO)
    include(CheckIPOSupported)
    check_ipo_supported(RESULT amb_ipo_ok OUTPUT amb_ipo_why)
    if(NOT amb_ipo_ok)
      message(FATAL_ERROR "AMB_LTO=ON: the compiler cannot do LTO (${amb_ipo_why}); configure with -DAMB_LTO=OFF")
    endif()
    foreach(t IN LISTS amb_speed_targets)
      set_property(TARGET ${t} PROPERTY INTERPROCEDURAL_OPTIMIZATION ON)
    endforeach()
  endif()
  if(AMB_PGO STREQUAL "generate")
    set(amb_pgo_flags "-fprofile-generate=${CMAKE_BINARY_DIR}/pgo" -fprofile-update=single)
  elseif(AMB_PGO STREQUAL "use")
    if(NOT IS_DIRECTORY "${CMAKE_BINARY_DIR}/pgo")
      message(FATAL_ERROR "AMB_PGO=use: no profile in ${CMAKE_BINARY_DIR}/pgo (build with -DAMB_PGO=generate and run the benchmark first)")
    endif()
    set(amb_pgo_flags "-fprofile-use=${CMAKE_BINARY_DIR}/pgo" -fprofile-partial-training -Wno-missing-profile)
  elseif(NOT AMB_PGO STREQUAL "")
    message(FATAL_ERROR "AMB_PGO=${AMB_PGO}: must be generate, use or empty")
  endif()
  if(amb_pgo_flags)
    foreach(t IN LISTS amb_speed_targets)
      set_property(TARGET ${t} APPEND PROPERTY COMPILE_OPTIONS ${amb_pgo_flags})
    endforeach()
    # Every executable that links the bench links the profiling runtime too.
    set_property(TARGET amb_bench APPEND PROPERTY INTERFACE_LINK_OPTIONS ${amb_pgo_flags})
  endif()
endfunction()
if(AMB_LTO OR NOT AMB_PGO STREQUAL "")
  cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL amb_apply_speed_flags)
endif()
