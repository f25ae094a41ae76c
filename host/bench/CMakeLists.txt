# host/bench: the lock-step scheduler, scenarios, reports (library amb_bench) and the hil_bench
# command line. hil_bench is written to build/hil_bench (RUNTIME_OUTPUT_DIRECTORY below), so the
# README's command is `build/hil_bench --scenario disturbance`. Headers: "bench/<name>.h".
# It needs the Verilated controller (verilator/amb_controller.cmake) and the float reference
# (host/controller); until both are in the tree the bench is skipped rather than breaking the build.
if(NOT EXISTS "${CMAKE_SOURCE_DIR}/verilator/amb_controller.cmake" OR
   NOT EXISTS "${CMAKE_SOURCE_DIR}/host/controller/CMakeLists.txt")
  message(STATUS "host/bench: skipped (needs verilator/amb_controller.cmake and host/controller)")
  set(AMB_BENCH_AVAILABLE OFF CACHE INTERNAL "")
  return()
endif()
set(AMB_BENCH_AVAILABLE ON CACHE INTERNAL "")

add_library(amb_bench STATIC
  scheduler.cpp
  hdl_loop.cpp
  float_loop.cpp
  signals.cpp
  metrics.cpp
  extensions.cpp
  shadow.cpp
  faults.cpp
  scenario.cpp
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
