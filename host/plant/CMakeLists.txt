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
