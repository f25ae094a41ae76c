# amb_plant: the nonlinear flexible-rotor plant (C++17, Eigen; no Verilator or LCM here). Its
# model files are read by host/model (model/plant_model.h); plant/model.h holds the types.
# Headers are included as "plant/<name>.h".
add_library(amb_plant STATIC
  block_product.cpp
  converter.cpp
  plant.cpp
  plant_rk4.cpp
  plant_transition.cpp
  touchdown.cpp)
target_include_directories(amb_plant PUBLIC "${CMAKE_SOURCE_DIR}/host")
target_link_libraries(amb_plant PUBLIC Eigen3::Eigen amb_golden amb_model)
target_compile_options(amb_plant PRIVATE -Wall -Wextra)
# Position-independent, because the plant FMU's shared library (host/fmi) links it too; with
# -fno-semantic-interposition GCC inlines as it does without -fPIC. Measured with callgrind on
# hil_bench --scenario disturbance --duration 0.1 (2026-12-25): Plant::step 312,888,761
# instructions with and without -fPIC (-fPIC alone: 317,528,761), the CSV byte for byte the same.
set_target_properties(amb_plant PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(amb_plant PRIVATE -fno-semantic-interposition)
